"""Foot contacts of a clip, from the height above the ground and the speed of heel and toe.

A point (heel or toe joint) is in contact while it is low AND slow. Two thresholds per quantity
give hysteresis: a point enters contact only below the strict `*_enter` values and leaves it
only above the loose `*_exit` values, so a noisy signal near one threshold does not chatter.
Afterwards gaps shorter than `min_gap_s` are filled and phases shorter than `min_contact_s`
dropped. A foot is in contact when its heel or its toe is.

Heights are measured from each point's own planted level: a heel or toe *joint* sits above the
sole (a CMU ankle about 10 cm, a toe joint about 6 cm), so "on the ground" means "at the height
this point has when the foot is planted". That level is the ground height plus the point's
clearance, estimated as a low percentile of the point's height over the clip (capped at
`max_clearance_m`) unless given. The ground height itself is estimated from the clip when not
given (`estimate_ground_height`), never assumed to be zero.

All thresholds are in metres and m/s, applied to clips already converted to metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InvariantError

#: Percentile of the per-frame lowest foot point taken as the ground: robust to a few frames of
#: marker glitches below the floor, and low enough for clips that spend most time in the air.
GROUND_PERCENTILE = 5.0


@dataclass(frozen=True)
class ContactOptions:
    """Contact detection thresholds (clip in metres, after unit conversion).

    height_enter_m / height_exit_m: height above the point's planted level to enter / leave
        contact [m]; defaults 2 cm / 4 cm.
    speed_enter_mps / speed_exit_mps: 3D speed to enter / leave contact [m/s]; defaults
        0.20 / 0.50 m/s (a planted foot on mocap moves < 0.05 m/s, a swing foot > 1 m/s).
    min_contact_s: shorter contact phases are dropped [s]; default 0.05 s (6 frames at 120 fps).
    min_gap_s: shorter gaps between contact phases are filled [s]; default 0.05 s.
    smoothing_s: width of the moving average applied to positions before differentiating [s];
        default 0.025 s (3 frames at 120 fps, 1 at 30 fps).
    clearance_percentile: percentile of a point's height over the clip taken as its planted
        height above the ground; default 5.
    max_clearance_m: cap on that estimate [m]; default 0.15 m (a foot never planted must not
        define "planted" as "wherever it hangs").
    """

    height_enter_m: float = 0.02
    height_exit_m: float = 0.04
    speed_enter_mps: float = 0.20
    speed_exit_mps: float = 0.50
    min_contact_s: float = 0.05
    min_gap_s: float = 0.05
    smoothing_s: float = 0.025
    clearance_percentile: float = 5.0
    max_clearance_m: float = 0.15

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            value = float(getattr(self, name))
            if not np.isfinite(value) or value < 0:
                raise InvariantError(f"ContactOptions.{name}", "a finite value >= 0", repr(value))
            object.__setattr__(self, name, value)
        if self.height_exit_m < self.height_enter_m:
            raise InvariantError(
                "ContactOptions.height_exit_m", f">= height_enter_m ({self.height_enter_m})", repr(self.height_exit_m)
            )
        if self.speed_exit_mps < self.speed_enter_mps:
            raise InvariantError(
                "ContactOptions.speed_exit_mps",
                f">= speed_enter_mps ({self.speed_enter_mps})",
                repr(self.speed_exit_mps),
            )
        if not 0.0 <= self.clearance_percentile <= 100.0:
            raise InvariantError(
                "ContactOptions.clearance_percentile", "a percentile in [0, 100]", repr(self.clearance_percentile)
            )


@dataclass(frozen=True)
class FootContacts:
    """Contacts of one foot over F frames.

    contact: (F,) bool, heel or toe in contact (after min-duration cleaning).
    heel: (F,) bool; toe: (F,) bool, per point.
    ground_height: world height of the ground [m].
    heel_clearance / toe_clearance: height of each point above the ground when planted [m].
    """

    contact: np.ndarray
    heel: np.ndarray
    toe: np.ndarray
    ground_height: float
    heel_clearance: float
    toe_clearance: float

    @property
    def phases(self) -> list[tuple[int, int]]:
        """Contact phases as (start, end_exclusive) frame indices."""
        return contact_phases(self.contact)


@dataclass(frozen=True)
class FeetContacts:
    """Contacts of both feet: `contacts` (F, 2) bool, column 0 left, column 1 right."""

    left: FootContacts
    right: FootContacts

    @property
    def contacts(self) -> np.ndarray:
        return np.stack([self.left.contact, self.right.contact], axis=1)

    @property
    def ground_height(self) -> float:
        return self.left.ground_height


def _points(what: str, points: np.ndarray) -> np.ndarray:
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or points.shape[0] < 1:
        raise InvariantError(what, "shape (F>=1, 3) [m]", f"shape {points.shape}")
    if not np.all(np.isfinite(points)):
        raise InvariantError(what, "finite positions", "NaN or infinite entries")
    return points


def _fps(fps: float) -> float:
    fps = float(fps)
    if not np.isfinite(fps) or fps <= 0:
        raise InvariantError("fps", "a positive frame rate", repr(fps))
    return fps


def estimate_ground_height(points: np.ndarray, percentile: float = GROUND_PERCENTILE) -> float:
    """Ground height [m] from foot points (F, K, 3) world [m] (or (F, 3)).

    The `percentile` of the per-frame lowest point's height: frames with a foot planted dominate
    any clip with ground contact, and a few glitching frames below the floor do not pull it down.
    """
    points = np.asarray(points, dtype=float)
    if points.ndim == 2:
        points = points[:, None, :]
    if points.ndim != 3 or points.shape[-1] != 3 or points.shape[0] < 1 or points.shape[1] < 1:
        raise InvariantError("foot points", "shape (F>=1, K>=1, 3) [m]", f"shape {points.shape}")
    if not np.all(np.isfinite(points)):
        raise InvariantError("foot points", "finite positions", "NaN or infinite entries")
    lowest = points[..., 2].min(axis=1)
    return float(np.percentile(lowest, percentile))


def contact_phases(mask: np.ndarray) -> list[tuple[int, int]]:
    """Runs of True in a (F,) bool mask as (start, end_exclusive) frame indices."""
    mask = np.asarray(mask, dtype=bool).ravel()
    padded = np.concatenate([[False], mask, [False]]).astype(np.int8)
    edges = np.flatnonzero(np.diff(padded))
    return [(int(a), int(b)) for a, b in zip(edges[0::2], edges[1::2])]


def _smooth(points: np.ndarray, window: int) -> np.ndarray:
    if window <= 1 or points.shape[0] < 3:
        return points
    window = min(window, points.shape[0] | 1)
    half = window // 2
    padded = np.pad(points, ((half, half), (0, 0)), mode="edge")
    kernel = np.ones(window) / window
    return np.stack([np.convolve(padded[:, k], kernel, mode="valid") for k in range(3)], axis=1)


def point_speed(points: np.ndarray, fps: float, smoothing_s: float = 0.0) -> np.ndarray:
    """(F,) 3D speed [m/s] of a point trajectory (F, 3) [m] (central differences)."""
    points = _points("points", points)
    fps = _fps(fps)
    if points.shape[0] < 2:
        return np.zeros(points.shape[0])
    window = int(round(smoothing_s * fps)) | 1
    smoothed = _smooth(points, window)
    return np.linalg.norm(np.gradient(smoothed, axis=0), axis=1) * fps


def hysteresis(enter: np.ndarray, stay: np.ndarray) -> np.ndarray:
    """(F,) bool state that switches on where `enter` holds and stays on while `stay` holds.

    Vectorised form of the two-threshold state machine: a frame is on when it lies in a run of
    `stay` frames that has had an `enter` frame at or before it.
    """
    stay = np.asarray(stay, dtype=bool)
    enter = np.asarray(enter, dtype=bool) & stay
    idx = np.arange(stay.shape[0])
    run_start = np.maximum.accumulate(np.where(stay & ~np.concatenate([[False], stay[:-1]]), idx, 0))
    last_enter = np.maximum.accumulate(np.where(enter, idx, -1))
    return stay & (last_enter >= run_start)


def clean_phases(mask: np.ndarray, min_contact: int, min_gap: int) -> np.ndarray:
    """Fill interior gaps shorter than `min_gap` frames, then drop phases shorter than
    `min_contact` frames. Returns a new (F,) bool mask."""
    out = np.asarray(mask, dtype=bool).copy()
    phases = contact_phases(out)
    for (_, end), (start, _) in zip(phases[:-1], phases[1:]):
        if start - end < min_gap:
            out[end:start] = True
    for start, end in contact_phases(out):
        if end - start < min_contact:
            out[start:end] = False
    return out


def _point_contact(
    points: np.ndarray, level: float, fps: float, opts: ContactOptions, min_contact: int, min_gap: int
) -> np.ndarray:
    height = points[:, 2] - level
    speed = point_speed(points, fps, opts.smoothing_s)
    enter = (height < opts.height_enter_m) & (speed < opts.speed_enter_mps)
    stay = (height < opts.height_exit_m) & (speed < opts.speed_exit_mps)
    return clean_phases(hysteresis(enter, stay), min_contact, min_gap)


def _clearance(points: np.ndarray, ground: float, opts: ContactOptions) -> float:
    raw = float(np.percentile(points[:, 2], opts.clearance_percentile)) - ground
    return float(np.clip(raw, 0.0, opts.max_clearance_m))


def detect_contacts(
    heel_pos: np.ndarray,
    toe_pos: np.ndarray,
    fps: float,
    ground_height: float | None = None,
    options: ContactOptions = ContactOptions(),
    heel_clearance: float | None = None,
    toe_clearance: float | None = None,
) -> FootContacts:
    """Contacts of one foot from its heel and toe trajectories.

    heel_pos, toe_pos: (F, 3) world positions [m] (e.g. ankle and toe joints of the source).
    fps: frame rate [1/s].
    ground_height: world ground height [m]; estimated from both points when None.
    heel_clearance, toe_clearance: height of the point above the ground when planted [m];
        estimated from the clip when None (see module docstring).
    """
    heel = _points("heel_pos", heel_pos)
    toe = _points("toe_pos", toe_pos)
    if heel.shape != toe.shape:
        raise InvariantError("toe_pos", f"shape {heel.shape} like heel_pos", f"shape {toe.shape}")
    fps = _fps(fps)
    ground = estimate_ground_height(np.stack([heel, toe], axis=1)) if ground_height is None else float(ground_height)
    if not np.isfinite(ground):
        raise InvariantError("ground_height", "a finite height [m]", repr(ground_height))
    heel_c = _clearance(heel, ground, options) if heel_clearance is None else float(heel_clearance)
    toe_c = _clearance(toe, ground, options) if toe_clearance is None else float(toe_clearance)
    min_contact = int(round(options.min_contact_s * fps))
    min_gap = int(round(options.min_gap_s * fps))
    heel_mask = _point_contact(heel, ground + heel_c, fps, options, min_contact, min_gap)
    toe_mask = _point_contact(toe, ground + toe_c, fps, options, min_contact, min_gap)
    foot = clean_phases(heel_mask | toe_mask, min_contact, min_gap)
    for mask in (foot, heel_mask, toe_mask):
        mask.flags.writeable = False
    return FootContacts(foot, heel_mask, toe_mask, ground, heel_c, toe_c)


def detect_feet_contacts(
    heel_pos: np.ndarray,
    toe_pos: np.ndarray,
    fps: float,
    ground_height: float | None = None,
    options: ContactOptions = ContactOptions(),
) -> FeetContacts:
    """Contacts of both feet; `.contacts` is (F, 2) bool (left, right).

    heel_pos, toe_pos: (F, 2, 3) world [m], index 1 is 0 = left, 1 = right. One ground height
    (given, or estimated from all four points) serves both feet.
    """
    heel_pos = np.asarray(heel_pos, dtype=float)
    toe_pos = np.asarray(toe_pos, dtype=float)
    for what, arr in (("heel_pos", heel_pos), ("toe_pos", toe_pos)):
        if arr.ndim != 3 or arr.shape[1:] != (2, 3):
            raise InvariantError(what, "shape (F, 2, 3) [m] (left, right)", f"shape {arr.shape}")
    if ground_height is None:
        ground_height = estimate_ground_height(np.concatenate([heel_pos, toe_pos], axis=1))
    left = detect_contacts(heel_pos[:, 0], toe_pos[:, 0], fps, ground_height, options)
    right = detect_contacts(heel_pos[:, 1], toe_pos[:, 1], fps, ground_height, options)
    return FeetContacts(left, right)


def foot_skate(points: np.ndarray, mask: np.ndarray, fps: float) -> float:
    """Mean horizontal speed [m/s] of a point (F, 3) [m] between consecutive contact frames.

    Only steps f -> f+1 with both frames in contact count; 0.0 when there is no such step.
    """
    points = _points("points", points)
    mask = np.asarray(mask, dtype=bool)
    if mask.shape != (points.shape[0],):
        raise InvariantError("mask", f"shape ({points.shape[0]},)", f"shape {mask.shape}")
    fps = _fps(fps)
    both = mask[1:] & mask[:-1]
    if not np.any(both):
        return 0.0
    step = np.linalg.norm(np.diff(points[:, :2], axis=0), axis=1)
    return float(step[both].mean() * fps)


def grow_phases(contacts: np.ndarray, reached: np.ndarray) -> np.ndarray:
    """Contacts (F, K) with every phase extended, backwards and forwards, over the adjoining
    frames where `reached` (F, K) holds: a foot that reaches the floor before the detected
    onset is in contact from that frame, and one still on the floor after the release stays."""
    out = np.array(contacts, bool)
    reached = np.asarray(reached, bool)
    frames = out.shape[0]
    for k in range(out.shape[1]):
        for start, end in contact_phases(out[:, k]):
            while start > 0 and reached[start - 1, k] and not out[start - 1, k]:
                start -= 1
                out[start, k] = True
            while end < frames and reached[end, k] and not out[end, k]:
                out[end, k] = True
                end += 1
    return out
