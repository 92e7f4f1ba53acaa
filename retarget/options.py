"""Options of a run (`RunOptions`) and the priority groups of its effectors."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

from .contacts import ContactOptions
from .errors import RetargetError, UnknownNameError
from .ik import SolverOptions

#: The effector groups of a run, in the default priority (paper 9.1): support foot (the base) >
#: swing foot > pelvis > head > hands.
PRIORITY_GROUPS = ("support_foot", "swing_foot", "pelvis", "head", "hands")


@dataclass(frozen=True)
class RunOptions:
    """Options of a run; every default is what `retarget run` uses.

    target: MJCF or URDF path (None = the bundled humanoid). map_path: joint map TOML (None = detect).
    target_up: the target rest pose's up axis ("+Y", ...; None = detect, see `mjcf.prepare_target`).
    scale, up, topic: reader options (None = auto-detect / auto-select).
    priorities: most important first; "support_foot" is always the base (it is listed for
        clarity and must come first); the others are "swing_foot", "pelvis", "head", "hands".
    reroot: plant the support foot as the fixed base (False: the pelvis is always the base).
    reach_windows, comfort_regions: use the target sidecar's [solver.joints] hints.
    foot_orientation_weight, pelvis_orientation_weight, limb_orientation_weight: orientation
        vs position trade-off of the feet, the pelvis, and head and hands (see
        `Effector.orientation_weight`); head and hands follow their transferred orientation
        lightly, which picks the source's arm twist among the many arm poses that reach a point
        and so keeps shoulders from flipping between them from frame to frame.
    blend_s: swing feet ease into landings / out of take-offs over this long [s].
    upper_body: solve head and hands (False: the upper body keeps the transferred rotations;
        used by `cleanup`).
    balance: the balance goal (`retarget.balance`): in stance the centre of mass is kept over
        the support polygon by moving the pelvis; its margin is reported per run either way.
    dynamic_balance: the dynamic balance goal (`balance.zmp_correction`): the zero-moment point
        of the centre of mass (cart-table model) is kept inside the planted feet's support
        polygon by a smooth horizontal shift of the pelvis over the whole clip.
    smooth_pelvis: hold the pelvis on a smooth path within the legs' reach and solve the legs
        again from it (`stages.pelvis`): the pelvis keeps the source's smoothness where re-rooting
        on the support foot left it jittering (a reference a physics tracker can follow); about
        1.6x the run time, so off by default.
    roll_planted_feet: a planted foot rolls over its sole's front edge at push-off and its back
        edge at heel strike, as the source's foot does (`stages.contacts.roll_planted_feet`);
        off by default: it brings the walks' pelvis within the legs' reach, but moves some foot
        figures the other way and, on the bundled sample's base switch at frame 2020, a body to
        31 m/s (the left thigh at frame 2019; bench/README.md "Rolling plants"). With
        smooth_pelvis that pass rolls the feet instead, where its legs cannot hold them flat.
    drop_reference_frame: drop a leading frame that is a reference pose (a T-pose that many
        CMU conversions put at frame 0) rather than motion; see `leading_reference_frame`.
    flat_feet: planted feet rest sole-flat on the floor (the target's rest pose defines
        "flat"; an ankle that cannot both pitch and roll plants as flat as its leg reaches,
        `planting.reachable_plan`); False keeps each phase's mean foot pose (a skeleton cleaned
        on itself).
    solver: CCD options. Every frame starts from its rotation transfer rather than from the
        previous solution (no warm start): the source's style stays and nothing drifts; random
        restarts are off and joint updates are capped at 0.25 rad because both trade temporal
        coherence for a few millimetres.
    """

    target: str | None = None
    map_path: str | None = None
    target_up: str | None = None
    scale: float | None = None
    up: str | None = None
    topic: str | None = None
    priorities: tuple[str, ...] = PRIORITY_GROUPS
    reroot: bool = True
    reach_windows: bool = True
    comfort_regions: bool = True
    foot_orientation_weight: float = 0.1
    pelvis_orientation_weight: float = 0.3
    limb_orientation_weight: float = 0.0
    blend_s: float = 0.1
    upper_body: bool = True
    balance: bool = False
    dynamic_balance: bool = False
    smooth_pelvis: bool = False
    roll_planted_feet: bool = False
    flat_feet: bool = True
    drop_reference_frame: bool = True
    contact: ContactOptions = field(default_factory=ContactOptions)
    solver: SolverOptions = field(
        default_factory=lambda: SolverOptions(
            warm_start=False, restarts=0, max_sweeps=4, polish_iterations=6, max_step_rad=0.25
        )
    )

    def __post_init__(self) -> None:
        priorities = tuple(self.priorities)
        unknown = [p for p in priorities if p not in PRIORITY_GROUPS]
        if unknown:
            raise UnknownNameError("priority group", unknown[0], PRIORITY_GROUPS)
        missing = [p for p in PRIORITY_GROUPS if p not in priorities]
        if missing or len(set(priorities)) != len(priorities) or priorities[0] != "support_foot":
            raise RetargetError(
                f"priorities must list each of {', '.join(PRIORITY_GROUPS)} once, support_foot first; "
                f"got {', '.join(priorities)}"
            )
        object.__setattr__(self, "priorities", priorities)

    def describe(self) -> dict:
        """JSON-ready view of the options (for the result's info and `/retarget/info`)."""
        out = asdict(self)
        out["solver"] = {k: (v.value if hasattr(v, "value") else v) for k, v in asdict(self.solver).items()}
        return out
