"""All exceptions and warnings raised by flexhinf, in one place.

Each exception subclasses the built-in that a caller would naturally catch
(``ValueError`` for bad values, ``TypeError`` for wrong types, ``RuntimeError`` for
numerical failures) and is named for what went wrong.  Messages name the offending
argument or key, the value found and what is allowed.

Every exception carries an ``exit_status`` class attribute, the status the ``flexhinf``
command exits with when it reports the exception: **2** for usage / input errors (a bad
argument, a malformed or unsafe file: the user must change what they give), **1** for
failures of a well-posed request (no solution at this gamma, a solver that did not verify,
an incompatible database).  ``argparse`` usage errors also exit with 2.
"""

from __future__ import annotations


class FlexhinfError(Exception):
    """Base class of every flexhinf exception.

    Attributes
    ----------
    exit_status : int
        Exit status of the ``flexhinf`` command for this exception (1: failure).
    """

    exit_status: int = 1


class InputError(FlexhinfError):
    """Base class of usage / input errors (``exit_status`` 2)."""

    exit_status = 2


# ----------------------------------------------------------------------------- input
class ShapeError(InputError, ValueError):
    """An array has the wrong shape (the message names the array and both shapes)."""


class NonFiniteError(InputError, ValueError):
    """An array or scalar contains NaN or infinity."""


class ArgumentError(InputError, ValueError):
    """An argument value is outside the allowed range or set."""


class ArgumentTypeError(InputError, TypeError):
    """An argument has the wrong type."""


class PhysicalParameterError(InputError, ValueError):
    """One or more arm parameters are non-physical or inconsistent.

    ``problems`` holds one ``(key, value, allowed)`` triple per problem found; the
    message lists them all.
    """

    def __init__(self, problems: list[tuple[str, object, str]]):
        self.problems = list(problems)
        lines = [f"  - {k} = {v!r}: {allowed}" for k, v, allowed in self.problems]
        super().__init__(
            f"{len(self.problems)} invalid arm parameter(s):\n" + "\n".join(lines)
        )


class ConfigError(InputError, ValueError):
    """A configuration / spec file cannot be read (syntax, unknown keys, types)."""


class ModelError(InputError, ValueError):
    """A model cannot be built or transformed as requested."""


# ------------------------------------------------------------------- linear synthesis
class InfeasibleGammaError(FlexhinfError, ValueError):
    """The requested attenuation level gamma is below the achievable optimum."""

    def __init__(self, message: str, *, gamma: float | None = None,
                 gamma_opt: float | None = None):
        self.gamma = gamma
        self.gamma_opt = gamma_opt
        super().__init__(message)


class CouplingConditionError(InfeasibleGammaError):
    """The coupling condition of measurement-feedback H-infinity control fails:
    ``rho(X Y) >= gamma^2`` (the two Riccati solutions are too large for this gamma)."""


class NotStabilizableError(FlexhinfError, ValueError):
    """(A, B) is not stabilizable (the message reports the offending eigenvalue)."""


class NotDetectableError(FlexhinfError, ValueError):
    """A detectability / imaginary-axis condition fails (reports the frequency)."""


class SynthesisAssumptionError(FlexhinfError, ValueError):
    """A standing assumption of H-infinity output-feedback synthesis fails (rank, zeros)."""


class NotHurwitzError(FlexhinfError, ValueError):
    """A matrix that must be Hurwitz (all eigenvalues in the open left half-plane) is not."""


class InternalModelError(InputError, ValueError):
    """Internal-model frequencies are invalid (repeated, negative, plant zero, ...)."""


class SolverError(FlexhinfError, RuntimeError):
    """A numerical solver failed or returned a result that does not verify."""


class MissingDependencyError(FlexhinfError, ImportError):
    """An optional dependency is not installed (the message names the extra to install)."""


# ---------------------------------------------------------------------- HJI / series
class ResonanceError(FlexhinfError, ArithmeticError):
    """The homogeneous HJI operator is (numerically) singular: a sum of eigenvalues of
    the closed-loop matrix F_* vanishes."""


class SpecError(InputError, ValueError):
    """A system spec (TOML / .mat / .npz) is malformed or unsafe."""


class MatFileError(InputError, ValueError):
    """A MATLAB MAT-file is malformed, truncated, of an unsupported level (v4, v7.3) or
    declares sizes beyond the reader's caps (:mod:`flexhinf.matv5`)."""


class ProblemTooLargeError(InputError, ValueError):
    """The requested series order is too large for the problem size (memory cap)."""


class NotPolynomialError(FlexhinfError, ValueError):
    """A vector field must be polynomial (or come with a Taylor order) and is not."""


# ------------------------------------------------------------------------ simulation
class SimulationSetupError(InputError, ValueError):
    """A simulation or sweep is set up inconsistently (dimensions, tolerances, times)."""


class SweepSpecError(InputError, ValueError):
    """A sweep specification is invalid (unknown parameters, empty grid, ...)."""


class DatabaseSchemaError(FlexhinfError, RuntimeError):
    """A results database was written by an incompatible schema version."""


class ControllerTypeError(InputError, TypeError):
    """An object given as a controller is of no supported kind (the message lists them)."""


class OutputPathError(InputError, ValueError):
    """A file or folder to be written cannot be used (read-only, a file where a folder is
    needed, a directory where a file is needed); raised before anything is computed."""


class ExecutorError(FlexhinfError, RuntimeError):
    """A sweep's executor cannot be started or reached (e.g. an unreachable Dask scheduler)."""


# -------------------------------------------------------------------------- warnings
class FlexhinfWarning(UserWarning):
    """Base class of flexhinf warnings."""


class ParameterConsistencyWarning(FlexhinfWarning):
    """Two over-determining parameters disagree; the message says which one wins."""


class NumericalAccuracyWarning(FlexhinfWarning):
    """A result was computed but its verification residual is larger than expected."""


class ControllerFileError(InputError, ValueError):
    """A controller file is unreadable, has unknown keys, or inconsistent sizes."""


class ModelMismatchError(InputError, ValueError):
    """A controller was designed for another model (its model hash differs)."""


class ExportError(InputError, ValueError):
    """Code generation cannot write where it was asked to (or cannot express the input)."""


class SeriesValidityWarning(FlexhinfWarning):
    """A design model contains terms whose Taylor series converge only in a small region."""
