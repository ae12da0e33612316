r"""The packing protocol between :class:`~flexhinf.sim.closed_loop.ClosedLoop` and the kernels.

A closed loop reaches the compiled kernels of :mod:`flexhinf.sim._loop` as two flat arrays
(one compiled kernel serves every plant / measurement / controller combination):

``il`` (int64)
    ``il[H_*]`` the header (:data:`HEADER`, ``N_HEADER`` ints), then ``il[O_*]`` one slot per
    block of :data:`BLOCKS` (``N_IL_HEAD`` ints in all), then the integer blocks (the
    monomial trees' ``parent`` / ``var`` arrays).  The slot of a float block holds its offset
    into ``fl``; the slots ``O_RN`` / ``O_DN`` hold the *lengths* of the reference /
    disturbance tables; the slots of the integer blocks (:data:`INT_BLOCKS`) hold offsets
    into ``il`` itself.
``fl`` (float64)
    The float blocks concatenated in the order of :data:`BLOCKS`, plus one trailing zero (so
    that an empty last block still has a valid offset).

Inside a block, fields have names too: ``FP_*`` in block ``fp``, ``PERT_*`` in ``pert``,
``VALID_*`` in ``valid``, and the integer codes ``PLANT_*``, ``MEAS_*``, ``TORQUE_*``,
``NOISE_*`` of the header.  Everything is a module-level ``int`` so that numba folds it into
the compiled code as a constant (no cost at run time).

:func:`pack` and :func:`unpack` are the two directions, used by ``ClosedLoop._pack`` and by
the tests (a round trip of every field).

Note for whoever edits this file: the kernels are compiled with ``cache=True``, and numba's
cache is keyed on the source file of the *kernel* (``_loop.py``), not on the modules whose
constants it folds in.  After changing a slot here, clear the cache
(``find src -name '__pycache__' -path '*sim*' -exec rm -r {} +``) or touch ``_loop.py``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields

import numpy as np

# --------------------------------------------------------------------------- header slots
H_PLANT_KIND = 0      #: PLANT_ARM or PLANT_LINEAR
H_N_PLANT = 1         #: plant state dimension n
H_MEAS_KIND = 2       #: MEAS_PHYSICAL, MEAS_DESIGN (5.3) or MEAS_MODAL (6.7)
H_N_COORDS = 3        #: length of the coordinate vector c
H_N_MEAS = 4          #: length of the measurement s
H_N_ETA = 5           #: controller states
H_M_DESIGN = 6        #: modes of the design model (design / modal measurements)
H_TORQUE_MODE = 7     #: TORQUE_SATURATE or TORQUE_STOP
H_PERT_ON = 8         #: 1: time-varying parametric perturbation (5.6.1) active
H_N_POLY = 9          #: nodes of the output polynomial p([s, eta]) (scalar torque)
H_N_DPOLY = 10        #: nodes of the dynamic map [q; p]([s, eta]) (n_eta + 1 outputs)
H_NOISE_KIND = 11     #: NOISE_NONE or NOISE_LINEAR
H_NOISE_SAMPLES = 12  #: number of noise samples (rows of block ``noise``)
H_N_DDENSE = 13       #: dense output columns of the dynamic map (block ``dcoef``, ``dcols``)
H_N_DSPARSE = 14      #: sparse entries of the dynamic map (blocks ``dsk``, ``dsj``, ``dsc``)
N_HEADER = 15

#: header fields in slot order (names of :class:`Header`)
HEADER = ("plant_kind", "n_plant", "meas_kind", "n_coords", "n_meas", "n_eta", "m_design",
          "torque_mode", "perturbation_on", "n_poly", "n_dpoly", "noise_kind",
          "noise_samples", "n_ddense", "n_dsparse")

# codes held in the header
PLANT_ARM = 0
PLANT_LINEAR = 1
MEAS_PHYSICAL = 0
MEAS_DESIGN = 1
MEAS_MODAL = 2
TORQUE_SATURATE = 0
TORQUE_STOP = 1
NOISE_NONE = 0
NOISE_LINEAR = 1  #: noise samples joined linearly (first-order hold)
MEAS_CODES = {"physical": MEAS_PHYSICAL, "design": MEAS_DESIGN, "modal": MEAS_MODAL}

# ------------------------------------------------------------------------ block slots
#: blocks; float blocks live in ``fl``, :data:`INT_BLOCKS` in ``il``.  Meaning:
#: fp (FP_*), pert (PERT_*), Ap/Bp linear plant, Md0/Nd/tipd design-model blocks (5.3),
#: Td modal transformation (6.7), Sel/er/erd measurement, F/G/Cc/Dc linear controller part,
#: coef (K,) output polynomial; the dynamic map [q; p]([s, eta]) of a polynomial dynamic
#: controller (n_eta + 1 outputs: eta' terms, then the torque; then ``coef`` is empty) on
#: the tree dparent/dvar (K2 nodes): dcoef (K2, n_ddense) row-major the dense output columns,
#: dcols (n_ddense,) their output indices, dsk/dsj/dsc (n_dsparse,) the other outputs'
#: nonzero coefficients as (node, output, value) triples, dbu (n_eta,) the torque factor
#: (eta'_i += dbu[i] p, for a state map that holds g2 p: an observer's input term);
#: ref_*/dist_* signals (ref_n/dist_n: table lengths, not blocks), M0_*/N_* payload split
#: of the mass matrix, tipp tip row Phi_e / L0, valid (VALID_*), pw/M0fi Sherman-Morrison
#: payload update, noise (noise_samples, n_meas) held noise, parent/var and dparent/dvar
#: the monomial trees.
BLOCKS = ("fp", "pert", "Ap", "Bp", "Md0", "Nd", "tipd", "Td", "Sel", "er", "erd", "F", "G",
          "Cc", "Dc", "coef", "ref_p", "ref_t", "ref_n", "ref_v", "dist_p", "dist_t", "dist_n",
          "dist_v", "M0_fixed", "M0_per", "N_fixed", "N_per", "tipp", "valid", "pw", "M0fi",
          "dcoef", "noise", "dsc", "dbu", "parent", "var", "dparent", "dvar", "dcols", "dsk", "dsj")
COUNT_SLOTS = ("ref_n", "dist_n")
INT_BLOCKS = ("parent", "var", "dparent", "dvar", "dcols", "dsk", "dsj")
FLOAT_BLOCKS = tuple(b for b in BLOCKS if b not in COUNT_SLOTS and b not in INT_BLOCKS)

(O_FP, O_PERT, O_AP, O_BP, O_MD0, O_ND, O_TIPD, O_TD, O_SEL, O_ER, O_ERD, O_F, O_G, O_CC,
 O_DC, O_COEF, O_RP, O_RT, O_RN, O_RV, O_DP, O_DT, O_DN, O_DV, O_M0F, O_M0P, O_NF, O_NP,
 O_TIPP, O_VALID, O_PW, O_M0FI, O_DCOEF, O_NOISE, O_DSC, O_DBU, O_PAR, O_VAR, O_DPAR, O_DVAR,
 O_DCOLS, O_DSK, O_DSJ) = range(N_HEADER, N_HEADER + len(BLOCKS))
N_IL_HEAD = N_HEADER + len(BLOCKS)

# ----------------------------------------------------------------- fields inside blocks
FP_TORQUE_LIMIT = 0      #: |u| bound [N m] (inf: none)
FP_PAYLOAD_MASS = 1      #: nominal payload mass (scaled by the perturbation)
FP_DIVERGENCE_BOUND = 2  #: |z|_inf beyond which a run is ``diverged``
FP_STATE_BOUND = 3       #: |x|_inf beyond which a run stops (``limit``)
FP_HUB_DAMPING = 4       #: F_h (arm only)
FP_COULOMB = 5           #: Coulomb amplitude (arm only)
FP_STRUCTURAL = 6        #: first of the m structural damping coefficients (arm only)

#: perturbation block: one (amplitude, omega, phase) triple per parameter of
#: ``closed_loop.PERTURBED_PARAMETERS``; PERT_<parameter> + PERT_AMP / PERT_OMEGA / PERT_PHASE
PERT_PAYLOAD = 0
PERT_HUB = 3
PERT_STRUCTURAL = 6
PERT_COULOMB = 9
PERT_AMP = 0
PERT_OMEGA = 1
PERT_PHASE = 2

VALID_DEFLECTION = 0   #: bound on |Phi_e' delta| / L0
VALID_MASS_MARGIN = 1  #: a trial state with mass denominator <= this is rejected
VALID_NOISE_DT = 2     #: sample period of the measurement noise [s] (:mod:`flexhinf.sim.noise`)


@dataclass(frozen=True)
class Header:
    """The integer header of ``il`` (slots ``H_*``, codes ``PLANT_*`` ...)."""

    plant_kind: int
    n_plant: int
    meas_kind: int
    n_coords: int
    n_meas: int
    n_eta: int
    m_design: int
    torque_mode: int
    perturbation_on: int
    n_poly: int
    n_dpoly: int = 0
    noise_kind: int = NOISE_NONE
    noise_samples: int = 0
    n_ddense: int = 0
    n_dsparse: int = 0


assert tuple(f.name for f in fields(Header)) == HEADER
assert len(HEADER) == N_HEADER


def pack(header: Header, blocks: Mapping[str, np.ndarray],
         ints: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """``(fl, il)`` from the header, the float blocks (missing: empty) and the int blocks.

    ``blocks`` must hold ``ref_t`` and ``dist_t`` (their lengths fill ``O_RN`` / ``O_DN``);
    ``ints`` the integer blocks of :data:`INT_BLOCKS` (missing: empty).
    """
    unknown = set(blocks) - set(FLOAT_BLOCKS) | set(ints) - set(INT_BLOCKS)
    if unknown:
        raise KeyError(f"unknown protocol blocks {sorted(unknown)}")
    il = np.zeros(N_IL_HEAD, dtype=np.int64)
    il[:N_HEADER] = [int(getattr(header, name)) for name in HEADER]
    chunks: list[np.ndarray] = []
    pos = 0
    for k, name in enumerate(BLOCKS):
        slot = N_HEADER + k
        if name == "ref_n":
            il[slot] = np.asarray(blocks["ref_t"]).size
        elif name == "dist_n":
            il[slot] = np.asarray(blocks["dist_t"]).size
        elif name in FLOAT_BLOCKS:
            a = np.asarray(blocks.get(name, np.zeros(0)), dtype=float).reshape(-1)
            il[slot] = pos
            chunks.append(a)
            pos += a.size
    fl = np.concatenate(chunks + [np.zeros(1)])
    tail: list[np.ndarray] = []
    ipos = N_IL_HEAD
    for name in INT_BLOCKS:
        a = np.asarray(ints.get(name, np.zeros(0)), dtype=np.int64).reshape(-1)
        il[N_HEADER + BLOCKS.index(name)] = ipos
        tail.append(a)
        ipos += a.size
    return fl, np.concatenate([il] + tail).astype(np.int64)


def unpack(fl: np.ndarray, il: np.ndarray) -> tuple[Header, dict[str, np.ndarray],
                                                    dict[str, np.ndarray]]:
    """Inverse of :func:`pack`: ``(header, float blocks (flat), int blocks)``."""
    header = Header(**{name: int(il[k]) for k, name in enumerate(HEADER)})
    starts = [(int(il[N_HEADER + BLOCKS.index(b)]), b) for b in FLOAT_BLOCKS]
    blocks: dict[str, np.ndarray] = {}
    for j, (s, b) in enumerate(starts):
        e = starts[j + 1][0] if j + 1 < len(starts) else fl.size - 1
        blocks[b] = np.array(fl[s:e])
    ints: dict[str, np.ndarray] = {}
    istarts = [int(il[N_HEADER + BLOCKS.index(b)]) for b in INT_BLOCKS] + [il.size]
    for j, b in enumerate(INT_BLOCKS):
        ints[b] = np.array(il[istarts[j]:istarts[j + 1]])
    return header, blocks, ints
