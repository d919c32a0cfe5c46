"""eigenbody: the thin face of the suite: command line, pipeline and scoring.

Public API::

    from eigenbody import run_capture, run_frame, default_config, score_frame, load_suite, run_suite
"""

from capture import EigenbodyError

from .config import Config, PipelineParams, default_config
from .evaluation import load_suite, run_suite
from .pipeline import FrameResult, prune_spurs, run_capture, run_frame
from .scoring import FrameScore, Score, score, score_frame

__all__ = [
    "EigenbodyError",
    "Config",
    "PipelineParams",
    "default_config",
    "FrameResult",
    "run_frame",
    "run_capture",
    "prune_spurs",
    "Score",
    "FrameScore",
    "score",
    "score_frame",
    "load_suite",
    "run_suite",
]
__version__ = "0.1.0"
