"""register: probabilistic registration of chains to a body graph; labels, skeleton, joints."""

from ._records import Candidate, Registration

__all__ = ["Candidate", "Registration"]
