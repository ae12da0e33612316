"""Chapter 4: domain of validity of the HJI inequality, the scalar example of 4.5."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..analysis import validity as V
from ..examples.scalar import ScalarExample
from .base import ChapterResult, Claim, FigureOut, RunContext

ORDERS = (1, 3, 5, 7, 9)
#: thesis 4.5: Lyapunov estimates for s = 2, 4, 8 (gamma = 1, k1 = 0.5), as printed
THESIS_LYAPUNOV = {2: 0.71, 4: 0.91, 8: 0.96}


def ordered(values: list[float], limited: list[bool], *, increasing: bool = True,
            strict: bool = True) -> bool | None:
    """Verdict on a monotone trend where some values are lower bounds (scan cap reached).

    For each consecutive pair: two measured values compare directly; a lower bound above a
    measured value proves the larger side (``b >= cap > a``); a lower bound on the side that
    should be smaller, or two lower bounds, cannot decide the pair.  Returns False if some
    pair contradicts the trend, else None if some pair is undecided, else True.
    """
    vals = values if increasing else values[::-1]
    lims = limited if increasing else limited[::-1]
    verdict: bool | None = True
    for (a, la), (b, lb) in zip(zip(vals, lims), zip(vals[1:], lims[1:])):
        if la:  # a is only a lower bound: b > a cannot be shown
            if not lb and b <= a:
                return False  # b measured below a lower bound of a
            verdict = None
            continue
        ok = (b > a) if strict else (b >= a - 1e-9)
        if not ok and not lb:
            return False
    return verdict


def _fmt(v: float, limited: bool) -> str:
    return (">= " if limited else "") + f"{v:.4f}"


def domains(gamma: float = 1.0, weight: float = 1.0, *, n_grid: int = 3000,
            orders: tuple[int, ...] = ORDERS, output_scale: float = 1.0,
            lyapunov: bool = True) -> dict[str, object]:
    """All domain measures of the scalar example: exact, and per order (a), (b), (c) and
    the worst-case domain of attraction of (4.18); ``limited`` flags values at the scan cap
    (lower bounds).  The Lyapunov estimate (c) in three readings of the constant a of
    (4.24): per s the tightest a(s) (``lyapunov``), one a for all orders (the largest a(s),
    ``lyapunov_common``; Lemma B.1 takes a independent of s) and a = 1 (``lyapunov_a1``)."""
    ex = ScalarExample(gamma=gamma, weight=weight, output_scale=output_scale)
    ex_num = V.domain_best_storage(ex, None, n_grid=n_grid)
    wc = V.worst_case_attraction(ex, None, n_grid=n_grid)
    out: dict[str, object] = {
        "gamma": gamma, "weight": weight, "output_scale": output_scale, "n_grid": n_grid,
        "exact_closed_form": ex.exact_domain(), "linear_closed_form": ex.linear_domain(),
        "exact_numeric": ex_num.radius, "exact_limited": ex_num.limited,
        "worst_case_exact": wc.radius, "worst_case_exact_limited": wc.limited,
    }
    rows = []
    lyap_a: list[float] = []  # the tightest a(s) of each order (s = order + 1)
    for k in orders:
        a = V.domain_truncated_storage(ex, k, n_grid=n_grid)
        b = V.domain_best_storage(ex, k, n_grid=n_grid)
        w = V.worst_case_attraction(ex, k, n_grid=n_grid)
        row = {"order": k, "truncated": a.radius, "truncated_note": a.note,
               "truncated_limited": a.limited, "best": b.radius, "best_limited": b.limited,
               "attraction": w.radius, "attraction_limited": w.limited}
        if lyapunov:
            c = V.lyapunov_estimate(ex, k + 1)
            lyap_a.append(c.a)
            row.update(lyapunov=c.k0_hat, lyapunov_a=c.a,
                       lyapunov_a1=V.lyapunov_estimate(ex, k + 1, a=1.0).k0_hat)
        rows.append(row)
    if lyapunov:
        a_common = max(lyap_a)
        for r, k in zip(rows, orders, strict=True):
            r["lyapunov_common"] = V.lyapunov_estimate(ex, k + 1, a=a_common).k0_hat
        out["a_common"] = a_common
    out["orders"] = rows
    return out


def lemma_b1(a_values: tuple[float, ...], s_values: tuple[int, ...] = tuple(range(2, 13)),
             k1: float = 0.5) -> dict[str, list[float]]:
    """k0_hat(s) of (4.28) for fixed constants a (Lemma B.1), s = 2..12."""
    ex = ScalarExample()
    return {f"{a:.6g}": [V.lyapunov_estimate(ex, s, k1=k1, a=a).k0_hat for s in s_values]
            for a in a_values}


def run(ctx: RunContext) -> ChapterResult:
    """Claims ch4.domain.* and the gamma / weighting effects, with figures."""
    n_grid = ctx.resolution(600, 3000, 12000)
    res = ChapterResult(chapter="ch4",
                        title="Chapter 4: domain of validity of nonlinear H-infinity control")
    ctx.progress("domains gamma = 1")
    d = ctx.cached({"ch4": "domains", "gamma": 1.0, "n": n_grid},
                   lambda: domains(1.0, n_grid=n_grid))
    rows = {r["order"]: r for r in d["orders"]}
    step = 3.0 / n_grid
    how_grid = (f"uniform grid of {n_grid} points on (0, 3] (step {step:.2g}) plus bisection to "
                "1e-10, both signs of x; a value at the cap 3 is a lower bound")
    exact = d["exact_numeric"]
    res.claims.append(Claim(
        id="ch4.domain.exact", thesis="4.5: exact domain of validity |atan(x)| <= gamma "
        "(gamma = 1: |x| <= tan 1 = 1.5574)", measured=round(exact, 6), unit="|x| <",
        holds=abs(exact - math.tan(1.0)) < 1e-6,
        how="exact u* = -x/sqrt(1-atan(x)^2) with the best storage (method (b): some V_x of "
            "the sign of x makes the HJI inequality hold pointwise); " + how_grid +
            "; holds if within 1e-6 of the closed form tan(gamma)", figure="fig4_domains"))
    lin = rows[1]["best"]
    res.claims.append(Claim(
        id="ch4.domain.linear", thesis="4.5: linear controller valid for |atan x| < gamma/"
        "sqrt(2), i.e. |x| < 0.85 for gamma = 1", measured=round(lin, 6), unit="|x| <",
        holds=abs(lin - math.tan(1 / math.sqrt(2))) < 1e-6 and abs(lin - 0.85) < 0.005,
        how="u = -x with the best storage (b); " + how_grid + "; holds if within 1e-6 of "
            "tan(1/sqrt 2) = 0.85451 and within print rounding (0.005) of 0.85",
        figure="fig4_domains"))
    for k in (3, 5, 7):
        r = rows[k]
        res.claims.append(Claim(
            id=f"ch4.domain.order{k}",
            thesis=f"Thm 4.1 / 4.5: the order-{k} controller (s = {k + 1}) has a larger domain "
                   "of validity than the linear one"
                   + (f"; Lyapunov estimate {THESIS_LYAPUNOV[k + 1]}" if k + 1 in
                      THESIS_LYAPUNOV else ""),
            measured=round(r["best"], 6), unit="|x| <",
            holds=bool(lin < r["best"] <= exact + 1e-9),
            how=f"Taylor truncation of u* to order {k} (SymPy) with the best storage (b); "
                + how_grid + f"; holds if larger than the linear domain {lin:.4f} and at most "
                f"the exact {exact:.4f}.  Side by side: (a) truncated storage of the same "
                f"order: {r['truncated']:.4f} ({r['truncated_note']}); (c) Lyapunov estimate "
                f"(4.28) with the tightest constant a(s) = {r['lyapunov_a']:.4g}: "
                f"{r['lyapunov']:.4f}, with one a = {d['a_common']:.4g} for all s: "
                f"{r['lyapunov_common']:.4f}, with a = 1: {r['lyapunov_a1']:.4f}",
            figure="fig4_domains"))
    best = [rows[k]["best"] for k in ORDERS]
    best_lim = [rows[k]["best_limited"] for k in ORDERS]
    mono = ordered(best, best_lim, strict=False)
    res.claims.append(Claim(
        id="ch4.domain.monotone", thesis="Thm 4.1: the larger s, the larger the domain of "
        "validity", measured=", ".join(f"{k}: {_fmt(b, lim)}" for k, b, lim in
                                       zip(ORDERS, best, best_lim)),
        unit="|x| < by order", holds=mono,
        how="best-storage domain (b) for orders 1, 3, 5, 7, 9; holds if non-decreasing in the "
            "order (values at the scan cap are lower bounds and decide a pair only from "
            "above); the Taylor series of u* converges only for |x| < 1, so high orders can "
            "lose validity beyond it", figure="fig4_domains"))
    att = [rows[k]["attraction"] for k in ORDERS]
    att_lim = [rows[k]["attraction_limited"] for k in ORDERS]
    res.claims.append(Claim(
        id="ch4.attraction.monotone", thesis="Thm 4.1: the domain of attraction D of the "
        "worst-case loop (4.18) with u*, w* truncated to order s - 1 grows with s",
        measured=", ".join(f"{k}: {_fmt(b, lim)}" for k, b, lim in zip(ORDERS, att, att_lim)),
        unit="|x| < by order", holds=ordered(att, att_lim, strict=False),
        how="(4.18) for the example: x' = u_{s-1}(x) + atan(x) w_{s-1}(x) (Taylor truncations, "
            "SymPy); a scalar system is attracted to 0 exactly on the interval where x x' < 0; "
            + how_grid + "; exact u*, w*: "
            + _fmt(d["worst_case_exact"], d["worst_case_exact_limited"]) +
            ".  Holds if non-decreasing in the order (pairs with a lower bound on the smaller "
            "side are undecided).  w* has no degree-1 term, so s = 2 gives x' = -x: global",
        figure="fig4_domains"))
    # (c) Lyapunov estimates: three readings of the constant a of (4.24)
    readings = (("", "lyapunov", "the tightest a(s) of (4.24) for each s (sup of |V_x g2| "
                 "(1-x)/x^s on (0, 1), mpmath)"),
                (".common", "lyapunov_common", f"one a for every s, a = max_s a(s) = "
                 f"{d['a_common']:.4g} (s = 2, 4, ..., 10; (4.24) and Lemma B.1 treat a as "
                 "independent of s)"),
                (".a1", "lyapunov_a1", "a = 1 (Lemma B.1 writes k1 for k1/a)"))
    for s_, printed in THESIS_LYAPUNOV.items():
        r = rows[s_ - 1]
        side = "; ".join(f"{key or 'base'}: {r[field]:.4f}" for key, field, _ in readings)
        for key, field, text in readings:
            res.claims.append(Claim(
                id=f"ch4.lyapunov.s{s_}{key}", thesis=f"4.5: Lyapunov estimate for s = {s_} "
                f"(gamma = 1, k1 = 0.5): |x| < {printed}", measured=round(r[field], 4),
                unit="|x| <", holds=abs(r[field] - printed) <= 0.005,
                how=f"(4.28) k0_hat = sup{{k0 < 1: a sum_{{j>=s-2}} k0^j < k1}}, k1 = 0.5, with "
                    f"{text}" + (f" = {r['lyapunov_a']:.4g}" if key == "" else "") +
                    f".  Readings side by side ({side}); the verdict of ch4.lyapunov.s{s_} uses "
                    "the tightest a(s), the only constant the example determines for a given "
                    "s.  Holds if within print rounding 0.005", figure="fig4_domains"))
    tight = [rows[k]["lyapunov"] for k in ORDERS]
    res.claims.append(Claim(
        id="ch4.lyapunov.monotone", thesis="Thm 4.1 proof, remark 1: a larger s always gives a "
        "larger k0_hat(s), regardless of the Lyapunov function", measured=", ".join(
            f"s = {k + 1}: {v:.4f}" for k, v in zip(ORDERS, tight)), unit="k0_hat",
        holds=bool(np.all(np.diff(tight) > 0)),
        how="(4.28) with the tightest constant a(s) of (4.24) for each s (the (c) estimate "
            "of ch4.lyapunov.s*): holds if strictly increasing in s.  Lemma B.1 proves "
            "monotonicity only for one a independent of s (claim ch4.lemma_b1); a(s) = "
            + ", ".join(f"{rows[k]['lyapunov_a']:.3g}" for k in ORDERS) + " is not monotone "
            "in s, so the remark needs the common constant", figure="fig4_domains"))
    b1 = ctx.cached({"ch4": "lemma_b1", "a": d["a_common"]},
                    lambda: lemma_b1((1.0, d["a_common"])))
    b1_ok = all(bool(np.all(np.diff(v) > 0)) for v in b1.values())
    res.claims.append(Claim(
        id="ch4.lemma_b1", thesis="Lemma B.1: for k0 < 1, k0_hat(s) of (4.28) is a monotonic "
        "(increasing) function of s", measured="; ".join(
            f"a = {a}: " + ", ".join(f"{v:.4f}" for v in vals) for a, vals in b1.items()),
        unit="k0_hat for s = 2..12", holds=b1_ok,
        how="(4.28) with k1 = 0.5 for a fixed a (a = 1 as in the proof, and the common a of "
            "ch4.lyapunov.s*.common), s = 2, 3, ..., 12, bisection to 1e-15 on the increasing "
            "function a k0^(s-2)/(1 - k0); holds if strictly increasing in s for both"))
    # gamma effect (Theorem 4.2)
    gammas = ctx.resolution((0.8, 1.0, 1.2), (0.6, 0.8, 1.0, 1.2, 1.4), (0.6, 0.8, 1.0, 1.2, 1.4))
    ctx.progress("gamma effect")
    gd = ctx.cached({"ch4": "gamma", "g": list(gammas), "n": n_grid}, lambda: [
        domains(g, n_grid=n_grid, orders=(1, 3), lyapunov=False) for g in gammas])
    b3 = [g["orders"][1]["best"] for g in gd]
    b3_lim = [g["orders"][1]["best_limited"] for g in gd]
    ex_g = [g["exact_closed_form"] for g in gd]
    v_gamma = ordered(b3, b3_lim)
    if not np.all(np.diff(ex_g) > 0):
        v_gamma = False
    res.claims.append(Claim(
        id="ch4.gamma", thesis="Thm 4.2: the larger gamma, the larger the domain of validity",
        measured=", ".join(f"{g}: {_fmt(b, lim)}" for g, b, lim in zip(gammas, b3, b3_lim)),
        unit="|x| < (order 3)", holds=v_gamma,
        how="best-storage domain (b) of the order-3 controller designed for each gamma, and "
            f"the exact domain tan(gamma); {how_grid}; holds if both increase strictly with "
            "gamma (a lower bound at the cap proves a pair only when it is the larger side; "
            "otherwise the pair, and the verdict, is not determined)", figure="fig4_gamma"))
    # weighting (Lemma 4.2): two readings
    ctx.progress("weighting")
    weights = (0.5, 1.0, 2.0)
    wd = ctx.cached({"ch4": "weight", "w": list(weights), "n": n_grid}, lambda: [
        domains(1.0, w, n_grid=n_grid, orders=(3,), lyapunov=False) for w in weights])
    od = ctx.cached({"ch4": "weight_output", "w": list(weights), "n": n_grid},
                    lambda: [domains(1.0, 1.0, n_grid=n_grid, orders=(3,), output_scale=w,
                                     lyapunov=False) for w in weights])
    bw = [w["orders"][0]["best"] for w in wd]
    bo = [w["orders"][0]["best"] for w in od]
    bo_lim = [w["orders"][0]["best_limited"] for w in od]
    eo = [w["exact_closed_form"] for w in od]
    v_out = ordered(bo, bo_lim, increasing=False)
    side_w = ("side by side: A = theta I on the whole z (verdict): " + ", ".join(
        f"{w}: {_fmt(b, lim)}" for w, b, lim in zip(weights, bo, bo_lim)) +
        "; theta on the state part only (ch4.weighting.state): " +
        ", ".join(f"{w}: {b:.4f}" for w, b in zip(weights, bw)))
    res.claims.append(Claim(
        id="ch4.weighting", thesis="Lemma 4.2: weighting the output, z = A (h; u) (4.35), with "
        "||A|| > 1 (< 1) shrinks (enlarges) the domain of validity", measured=", ".join(
            f"{w}: {_fmt(b, lim)}" for w, b, lim in zip(weights, bo, bo_lim)),
        unit="|x| < (order 3)", holds=v_out,
        how="reading of (4.35) as printed: z = theta (x, u), A = theta I with theta = 0.5, 1, 2, "
            "the order-3 controller designed for that output, best storage (b); " + how_grid +
            "; holds if strictly decreasing in theta (a lower bound at the cap decides a pair "
            "only as the larger side).  Exact domains tan(gamma/theta): " + ", ".join(
                f"{w}: {e:.4g}" for w, e in zip(weights, eo)) + " (the problem is the "
            "unweighted one at level gamma/theta).  " + side_w))
    same = bool(np.ptp(bw) <= 1e-9)
    res.claims.append(Claim(
        id="ch4.weighting.state", thesis="Lemma 4.2 under the reading z = (theta x, u) (weight "
        "on the state part of z only)", measured=", ".join(
            f"{w}: {b:.4f}" for w, b in zip(weights, bw)), unit="|x| < (order 3)",
        holds=same,
        how="a fact by construction, not a test of the lemma: with z = (theta x, u) the exact "
            "solution is u* = theta v(x), the order-3 controller scales with theta and the HJI "
            "inequality with theta^2, so the domain cannot depend on theta; computed as for "
            "ch4.weighting; holds if the three domains agree within 1e-9 (spread "
            f"{float(np.ptp(bw)):.2g})"))
    res.figures.append(_fig_domains(d))
    res.figures.append(_fig_gamma(gammas, gd))
    res.notes = _notes(d, rows, gammas, b3, b3_lim, weights, bo, bo_lim, bw)
    return res


def _notes(d: dict, rows: dict, gammas: tuple, b3: list, b3_lim: list, weights: tuple,
           bo: list, bo_lim: list, bw: list) -> str:
    """Markdown notes generated from the numbers of this run."""
    zero = [k for k in ORDERS if rows[k]["truncated"] == 0.0]
    pos = [f"order {k}: {_fmt(rows[k]['truncated'], rows[k]['truncated_limited'])}"
           for k in ORDERS if rows[k]["truncated"] > 0.0]
    best = [rows[k]["best"] for k in ORDERS]
    drops = [f"order {k2} ({b2:.4f}) < order {k1} ({b1:.4f})" for (k1, b1), (k2, b2) in
             zip(zip(ORDERS, best), zip(ORDERS[1:], best[1:])) if b2 < b1 - 1e-9]
    tight = [rows[k]["lyapunov"] for k in ORDERS]
    t_drops = [f"s = {k2 + 1} ({b2:.4f}) < s = {k1 + 1} ({b1:.4f})" for (k1, b1), (k2, b2)
               in zip(zip(ORDERS, tight), zip(ORDERS[1:], tight[1:])) if b2 <= b1]
    miss = [f"s = {s}: {rows[s - 1]['lyapunov']:.3f} / {rows[s - 1]['lyapunov_common']:.3f} / "
            f"{rows[s - 1]['lyapunov_a1']:.3f} vs {p}" for s, p in THESIS_LYAPUNOV.items()]
    hit = [s for s, p in THESIS_LYAPUNOV.items()
           if any(abs(rows[s - 1][f] - p) <= 0.005
                  for f in ("lyapunov", "lyapunov_common", "lyapunov_a1"))]
    att = ", ".join(f"{k}: {_fmt(rows[k]['attraction'], rows[k]['attraction_limited'])}"
                    for k in ORDERS)
    parts = [
        "Scalar example of 4.5 (x' = u + atan(x) w, z = (x, u)) solved in closed form: "
        "V_x = 2x/sqrt(1 - atan(x)^2/gamma^2).  Three domain measures side by side.",
        "(a) truncated storage of the same order: the HJI inequality fails next to 0 for "
        f"orders {', '.join(map(str, zero)) or 'none'} (the first neglected Taylor term is "
        "positive)" + (f"; it holds on {'; '.join(pos)}" if pos else "") + ".",
        f"(b) best storage: from the linear {d['linear_closed_form']:.4f} towards the exact "
        f"{d['exact_closed_form']:.4f}: " + ", ".join(f"{k}: {b:.4f}" for k, b in
                                                       zip(ORDERS, best)) +
        ("; not monotone in the order: " + "; ".join(drops) if drops else
         "; non-decreasing in the order") + ".",
        "(c) Lyapunov estimate (4.28), constant a of (4.24) computed in mpmath: tightest "
        "a(s) / one a for all s / a = 1 give " + "; ".join(miss) + (
            ": none reproduces the printed value" if not hit else
            f": printed value matched for s = {hit}") + ".  With a(s) the estimate is " +
        ("not monotone (" + "; ".join(t_drops) + "): Lemma B.1 needs one a for all s"
         if t_drops else "increasing in s") + ".",
        f"Worst-case loop (4.18), domain of attraction by order: {att}.",
        "Theorem 4.2 (order 3): " + ", ".join(f"gamma {g}: {_fmt(b, lim)}" for g, b, lim in
                                              zip(gammas, b3, b3_lim)) + ".",
        "Lemma 4.2 with A = theta I on the whole z (order 3): " + ", ".join(
            f"theta {w}: {_fmt(b, lim)}" for w, b, lim in zip(weights, bo, bo_lim)) +
        "; with theta on the state part only the domain is " +
        ("the same for every theta, by construction" if np.ptp(bw) <= 1e-9 else
         "not constant (" + ", ".join(f"{b:.4f}" for b in bw) + ")") + ".",
    ]
    return "  ".join(parts)


def _fig_domains(d: dict[str, Any]) -> FigureOut:
    import matplotlib.pyplot as plt

    rows = d["orders"]
    ks = [r["order"] for r in rows]
    fig, ax = plt.subplots(figsize=(7.5, 5.6))
    w = 0.25
    x = np.arange(len(ks))
    ax.bar(x - w, [r["truncated"] for r in rows], w, label="(a) truncated storage")
    ax.bar(x, [r["best"] for r in rows], w, label="(b) best storage")
    ax.bar(x + w, [r["lyapunov_common"] for r in rows], w,
           label=f"(c) Lyapunov estimate (4.28), one a = {d['a_common']:.3g}")
    ax.plot(x + w, [r["lyapunov"] for r in rows], "kv", ms=5,
            label="(c) with the tightest a(s) per s")
    pk = [i for i, k in enumerate(ks) if k + 1 in THESIS_LYAPUNOV]
    ax.plot(x[pk] + w, [THESIS_LYAPUNOV[ks[i] + 1] for i in pk], "r*", ms=11,
            label="(c) printed in 4.5 (thesis)")
    ax.plot([x[ks.index(1)]], [0.85], "rP", ms=9, label="linear, printed in 4.5: 0.85")
    ax.axhline(d["exact_closed_form"], color="k", ls="--", label="exact: tan(gamma)")
    ax.axhline(d["linear_closed_form"], color="gray", ls=":", label="linear: tan(gamma/sqrt 2)")
    ax.set_xticks(x, [str(k) for k in ks])
    ax.set_xlabel("controller order k (s = k + 1)")
    ax.set_ylabel("half-width of the domain |x| < r")
    ax.set_title("Domain of validity of the HJI inequality, example 4.5 (gamma = 1)")
    ax.legend(fontsize=7, ncol=2, loc="upper center", bbox_to_anchor=(0.5, -0.14))
    fig.tight_layout()
    return FigureOut(name="fig4_domains", figure=fig,
                     caption="Domain of validity vs controller order by three "
                     "methods, with the exact and linear closed forms; the Lyapunov estimate "
                     "(c) with one constant a for all s (monotone by Lemma B.1) and, as "
                     "markers, with the tightest a(s) for each s; red stars: the Lyapunov "
                     "estimates printed in Sec. 4.5, red plus: the printed linear domain 0.85.")


def _fig_gamma(gammas: Sequence[float], gd: list[dict[str, Any]]) -> FigureOut:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(gammas, [g["exact_closed_form"] for g in gd], "k--", label="exact tan(gamma)")
    ax.plot(gammas, [g["orders"][0]["best"] for g in gd], "o-", label="linear (b)")
    ax.plot(gammas, [g["orders"][1]["best"] for g in gd], "s-", label="order 3 (b)")
    ax.set_xlabel("attenuation level gamma")
    ax.set_ylabel("half-width of the domain |x| < r")
    ax.set_title("Effect of gamma on the domain of validity (Theorem 4.2)")
    ax.legend()
    fig.tight_layout()
    return FigureOut(name="fig4_gamma", figure=fig, caption="Domain of validity vs gamma.")
