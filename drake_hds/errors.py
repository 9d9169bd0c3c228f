"""Errors that the ``drake-hds`` command reports as one line and a non-zero exit."""


class InputError(ValueError):
    """Bad user input: a file, a key or a value that is not what was expected.

    The message names the file (where there is one), the key and what was expected, so that
    ``drake-hds`` can print it as a single line.
    """


class SimulationDivergedError(RuntimeError):
    """A simulation produced non-finite values or its integrator collapsed.

    The message says when (simulated time) and in which system.
    """
