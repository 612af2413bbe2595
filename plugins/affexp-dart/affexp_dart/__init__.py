"""affexp-dart: the DART physics simulator plugin for affexp (``simulator=dart``).

Importing the package is cheap; dartpy is loaded when :mod:`affexp_dart.simulator` is.
"""

__all__ = ["DartSimulator"]


def __getattr__(name: str):
    if name == "DartSimulator":
        from affexp_dart.simulator import DartSimulator

        return DartSimulator
    raise AttributeError(name)
