"""eigenbody: the thin face of the suite: command line, pipeline and scoring."""

from capture import EigenbodyError

__all__ = ["EigenbodyError"]
__version__ = "0.1.0"
