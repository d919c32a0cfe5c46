"""register: probabilistic registration of chains to a body graph; labels, skeleton, joints.

Paper Section 3 (Eq. 1). See docs/register.md.
"""

from ._io import read_joints_json, read_trc, write_joints_json, write_trc
from ._labels import label_volume
from ._model import (
    AxisCue,
    BodyModel,
    JointSpec,
    LogNormalPrior,
    PartSpec,
    body_model_from_dict,
    builtin_model_path,
    default_body_model,
    load_body_model,
)
from ._params import RegisterParams
from ._plot import plot_registration
from ._records import Candidate, Registration
from ._register import register
from ._report import format_report

HUMAN: BodyModel = default_body_model()

__all__ = [
    "Candidate",
    "Registration",
    "BodyModel",
    "PartSpec",
    "JointSpec",
    "AxisCue",
    "LogNormalPrior",
    "HUMAN",
    "default_body_model",
    "load_body_model",
    "body_model_from_dict",
    "builtin_model_path",
    "RegisterParams",
    "register",
    "label_volume",
    "write_joints_json",
    "read_joints_json",
    "write_trc",
    "read_trc",
    "format_report",
    "plot_registration",
]
