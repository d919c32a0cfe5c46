"""Synthesized captures: a posed subject (or a pose sequence) rendered by a rig, with truth."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from types import MappingProxyType

import numpy as np

from capture import Capture, EigenbodyError, Frame, Rig

from ._body import pose_body
from ._noise import Noise, apply_noise, choose_cameras
from ._params import DEFAULTS
from ._pose import POSES, Pose, interpolate_poses, mirror_pose, random_pose
from ._render import render, render_shaded
from ._rig import perturb_rig, ring_rig
from ._subject import Subject, default_subject, random_subject

__all__ = ["synthesize", "SEQUENCES", "pose_sequence"]

#: Named pose sequences: keyframes spread evenly over the frames.
SEQUENCES: dict[str, tuple[Pose, ...]] = {
    # A full stride: right leg forward, left leg forward, back to the start.
    "walk_cycle": (POSES["walk"], mirror_pose(POSES["walk"], "walk_left"), POSES["walk"]),
    # Arms rise from hanging to the side until the right hand touches the head.
    "touch_head": (POSES["stand"], POSES["a_pose"], POSES["hand_on_head"]),
    # Arms lower from a T until they hang against the trunk (open -> contact).
    "arms_down": (POSES["t_pose"], POSES["a_pose"], POSES["arms_at_sides"]),
}


def _resolve_subject(subject) -> Subject:
    if subject is None:
        return default_subject()
    if isinstance(subject, Subject):
        return subject
    if isinstance(subject, int | np.integer) and not isinstance(subject, bool):
        return random_subject(int(subject), "any")
    raise EigenbodyError(f"synthesize: subject must be a Subject, a seed or None, got {subject!r}")


def _as_pose(p, rng, where: str) -> Pose:
    if isinstance(p, Pose):
        return p
    if isinstance(p, str):
        if p == "random":
            return random_pose(rng)
        if p in POSES:
            return POSES[p]
        raise EigenbodyError(
            f"{where}: unknown pose {p!r}; poses are {', '.join(POSES)}, 'random', "
            f"or a sequence: {', '.join(SEQUENCES)}"
        )
    raise EigenbodyError(f"{where}: expected a pose name or synth.Pose, got {type(p).__name__}")


def pose_sequence(subject: Subject, keyframes: Sequence[Pose], frames: int) -> list[Pose]:
    """``frames`` poses through the keyframes (spread evenly; linear in angle between).

    Contacts of each keyframe are fitted for the subject first, so in-between
    frames blend the angles the subject really uses at the keyframes.
    """
    keys = [pose_body(subject, k).pose if k.contacts else k for k in keyframes]
    if frames == 1 or len(keys) == 1:
        return [keys[0]] * frames
    out = []
    for i in range(frames):
        s = i * (len(keys) - 1) / (frames - 1)
        k = min(int(np.floor(s)), len(keys) - 2)
        t = s - k
        if t < 1e-9:
            out.append(keys[k])
        elif t > 1 - 1e-9:
            out.append(keys[k + 1])
        else:
            out.append(interpolate_poses(keys[k], keys[k + 1], t,
                                         name=f"{keys[k].name}->{keys[k + 1].name}@{t:.2f}"))
    return out


def synthesize(pose="t_pose", subject=None, rig: Rig | None = None, frames: int = DEFAULTS.frames,
               noise: Noise | str | None = None, seed: int = DEFAULTS.seed, progress: bool = False,
               position_m=(0.0, 0.0, 0.0), heading_deg: float = 0.0, images: bool = False,
               label_arrays: bool = True, perturb: float = 0.0, lazy: bool = False) -> Capture:
    """Render a synthetic capture with ground truth, in memory.

    Parameters
    ----------
    pose : str, Pose or sequence
        A library pose name (the same every frame), ``"random"`` (a new
        random pose each frame), a name of :data:`SEQUENCES`, a ``Pose``, or a
        sequence of poses/names used as keyframes spread over the frames.
    subject : Subject, int or None
        A subject, a seed for ``random_subject(seed, "any")``, or the default adult.
    rig : capture.Rig, optional
        Defaults to ``ring_rig()`` (see :data:`synth.DEFAULTS`).
    frames : int
        Number of frames.
    noise : Noise, dict or str, optional
        Silhouette noise: a :class:`Noise`, a dict of its fields, or the
        ``"key=value,..."`` form of :meth:`Noise.parse`.
    seed : int
        Seeds random poses, the choice of dropped/corrupted cameras and the noise.
    progress : bool
        Show a tqdm progress bar over frames.
    position_m, heading_deg :
        Placement of the subject (see :func:`synth.pose_body`).
    images : bool
        Also store shaded colour pictures as the capture's images.
    label_arrays : bool
        Store each camera's clean part-label image in the truth arrays
        (``truth["arrays"]["labels_<camera>"]``, (h, w) uint8).
    perturb : float
        If > 0, render with ``rig`` but give the capture a calibration
        perturbed by :func:`synth.perturb_rig` (scale ``perturb``, seeded by
        ``seed``); the true rig is kept in ``metadata["synth"]["true_rig"]``.
    lazy : bool
        Render each frame only when it is asked for (``capture.frame(i)``,
        or while ``capture.write_capture`` writes it), so that long sequences
        never sit in memory; the same frame renders identically every time.
        Without it every frame is rendered now (with a progress bar if asked).

    Returns
    -------
    capture.Capture
        ``frame.truth`` is ``Body.to_truth()`` of the frame (plus label arrays);
        ``capture.metadata["synth"]`` records subject, poses, seeds, noise and
        the dropped/corrupted cameras.
    """
    if not isinstance(frames, int | np.integer) or frames < 1:
        raise EigenbodyError(f"synthesize: frames must be a positive integer, got {frames!r}")
    frames = int(frames)
    try:
        seed = int(seed)
    except (TypeError, ValueError) as exc:
        raise EigenbodyError(f"synthesize: seed must be an integer, got {seed!r}") from exc
    subj = _resolve_subject(subject)
    rig = ring_rig() if rig is None else rig
    if not isinstance(rig, Rig):
        raise EigenbodyError(f"synthesize: rig must be a capture.Rig, got {type(rig).__name__}")
    if noise is None:
        noise = Noise()
    elif isinstance(noise, str):
        noise = Noise.parse(noise, "synthesize: noise")
    elif isinstance(noise, Mapping):
        noise = Noise.from_dict(noise, "synthesize: noise")
    elif not isinstance(noise, Noise):
        raise EigenbodyError(f"synthesize: noise must be a synth.Noise or a string, got {type(noise).__name__}")
    rng = np.random.default_rng(seed)

    if isinstance(pose, str) and pose in SEQUENCES:
        poses, spec = pose_sequence(subj, SEQUENCES[pose], frames), f"sequence:{pose}"
    elif isinstance(pose, str) and pose == "random":
        poses, spec = [random_pose(rng, f"random_{i:06d}") for i in range(frames)], "random"
    elif isinstance(pose, Pose | str):
        p = _as_pose(pose, rng, "synthesize: pose")
        poses, spec = [p] * frames, p.name
    elif isinstance(pose, Sequence) and len(pose) > 0:
        keys = [_as_pose(p, rng, f"synthesize: pose[{i}]") for i, p in enumerate(pose)]
        poses, spec = pose_sequence(subj, keys, frames), "keyframes:" + ",".join(k.name for k in keys)
    else:
        raise EigenbodyError(f"synthesize: pose must be a name, a Pose or a non-empty sequence, got {pose!r}")

    dropped, corrupted = choose_cameras(rig.names, noise, rng)
    out_rig = rig.subset([n for n in rig.names if n not in dropped]) \
        if dropped and noise.drop_mode == "remove" else rig

    try:
        perturb = float(perturb)
    except (TypeError, ValueError) as exc:
        raise EigenbodyError(f"synthesize: perturb must be a number, got {perturb!r}") from exc
    if not perturb >= 0:
        raise EigenbodyError(f"synthesize: perturb must be >= 0, got {perturb}")
    cap_rig = perturb_rig(out_rig, perturb, seed) if perturb > 0 else out_rig

    bodies: dict[int, object] = {}

    def make_frame(i: int) -> Frame:
        key = id(poses[i])
        body = bodies.get(key)
        if body is None:
            body = pose_body(subj, poses[i], position_m, heading_deg)
            bodies.clear()  # consecutive identical poses reuse the body
            bodies[key] = body
        sil, lab = render(body, out_rig, labels=True)
        if not noise.is_clean:
            frng = np.random.default_rng([seed, i])
            sil = {n: apply_noise(m, noise, frng, corrupted=n in corrupted,
                                  dropped=n in dropped and noise.drop_mode == "empty")
                   for n, m in sil.items()}
        truth = body.to_truth()
        truth["frame_index"] = i
        if label_arrays:
            truth["arrays"] = {f"labels_{n}": lab[n] for n in out_rig.names}
        imgs = render_shaded(body, out_rig) if images else {}
        frame = Frame(f"{i:06d}", MappingProxyType(sil), MappingProxyType(imgs), truth)
        frame.validate(cap_rig)
        return frame

    metadata = {
        "provenance": {"tool": "synth", "generator": "eigenbody synth"},
        "up_axis": "+z",
        "synth": {
            "seed": seed,
            "pose": spec,
            "poses": [p.name for p in poses],
            "frames": frames,
            "subject": subj.to_dict(),
            "position_m": [float(v) for v in np.asarray(position_m, dtype=np.float64).reshape(3)],
            "heading_deg": float(heading_deg),
            "noise": noise.to_dict(),
            "noise_seed": seed,
            "dropped_cameras": dropped,
            "drop_mode": noise.drop_mode,
            "corrupted_cameras": corrupted,
            "rig_cameras": rig.names,
            "label_arrays": bool(label_arrays),
            "images": bool(images),
            "perturb": perturb,
        },
    }
    if perturb > 0:
        metadata["synth"]["true_rig"] = out_rig.to_dict()
    if lazy:
        ids = tuple(f"{i:06d}" for i in range(frames))
        last: dict[str, Frame] = {}

        def load(frame_id: str) -> Frame:
            if frame_id not in last:
                last.clear()
                last[frame_id] = make_frame(int(frame_id))
            return last[frame_id]

        return Capture(cap_rig, ids, MappingProxyType(metadata), None, load)
    it = range(frames)
    if progress:
        from tqdm import tqdm

        it = tqdm(it, desc="render", unit="frame")
    return Capture.from_frames(cap_rig, [make_frame(i) for i in it], metadata)
