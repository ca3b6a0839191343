"""The exception hierarchy of drift_env. Every error raised by the Rust core is one of these.

``DriftError`` is the base. Errors about a value the caller passed are also ``ValueError``s, so
``except ValueError`` works as for any other library.
"""

from __future__ import annotations


class DriftError(Exception):
    """Base class of every error raised by drift_env's physics core."""


class InvalidParameterError(DriftError, ValueError):
    """A vehicle parameter is out of its physical range (the message names it and the range)."""


class InvalidArgumentError(DriftError, ValueError):
    """A function argument is out of range or has the wrong shape (the message names it)."""


class NoSteadyStateError(DriftError, ValueError):
    """The triple (R, V, beta) has no steady state; the message says which condition failed."""


class ControllerDesignError(DriftError, ValueError):
    """A controller cannot be designed (weights not positive definite, no stabilising solution)."""


class UntrustedFileError(DriftError, ValueError):
    """Loading the file would unpickle it (which can run code) and the caller did not say it is trusted."""


class SimulationError(DriftError, RuntimeError):
    """The simulated state left the finite numbers."""


def _hand_over() -> None:
    """Gives the Rust core the classes it raises, once, when drift_env is imported (the bindings
    import nothing from the package)."""
    from drift_env import _core

    raised = (InvalidParameterError, InvalidArgumentError, NoSteadyStateError, SimulationError, ControllerDesignError)
    _core._use_errors({error.__name__: error for error in raised})


_hand_over()
