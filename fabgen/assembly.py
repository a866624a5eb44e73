"""Stage 2 helpers: what makes a finger's parts go together, from the design's ``assembly`` block.

:func:`link_features` and :func:`flexure_features` give the extra
:class:`~fabgen.geometry.shapes.LinkShape` / ``FlexureShape`` fields of one part
(per-axis fit, cross pins, labels, the smooth crossing channel and how it is
printed, the base's mount and rounded exit, the tip's termination);
:func:`coupon_shapes` the fit-test pair. The rules that place each feature are
:mod:`fabgen.geometry.layout`'s; a design that leaves one no room is refused
here, before any mesh, naming the field. :func:`joint_play` is the angular
play the fit leaves each joint, and what it does to the fingertip.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .design import Design, FingerSpec
from .design.assembly import AssemblySpec
from .enums import Termination
from .errors import DesignError
from .geometry import layout
from .geometry.channel import channel_fits, channel_reach_z_mm
from .geometry.features import PinHoles, pocket_play_rad
from .geometry.shapes import FlexureShape, LinkShape, channel_pocket_wall_mm
from .mechanics.chain import Chain
from .units import STANDARD_GRAVITY_M_PER_S2

#: layer height of the ABS links' print (fabgen's ABS profile): a level channel's section allows for it
ABS_LAYER_MM = 0.2


def _pins(a: AssemblySpec, finger: FingerSpec, min_wall_mm: float) -> PinHoles | None:
    """The finger's cross-pin holes (one flexure section per finger, so one placement)."""
    if not a.pin.enabled:
        return None
    f, t = finger.modules[0].flexure, finger.modules[0].tendon
    reach = channel_reach_z_mm(t.channel_diameter_mm / 2, t.chamfer_mm, ABS_LAYER_MM)  # a level mouth
    return layout.pin_holes(a.pin.diameter_mm, a.pin.clearance_mm, f.tab_mm, f.width_mm, reach, min_wall_mm)


def link_features(design: Design, finger: FingerSpec, index: int, entry: int, exit_: int) -> dict:
    """The assembly fields of link ``index`` (0 the base, n the tip) whose channel runs ``entry`` -> ``exit_``."""
    a, wall, n = design.assembly, design.min_wall_mm, finger.n_joints
    link = finger.base_link if index == 0 else finger.modules[index - 1].link
    tendon = finger.modules[max(index - 1, 0)].tendon
    f = finger.modules[0].flexure
    pocket_depth = f.tab_mm + a.fit.depth_clearance_mm
    pins = _pins(a, finger, wall)
    values = dict(thickness_clearance_mm=a.fit.thickness_clearance_mm,
                  depth_clearance_mm=a.fit.depth_clearance_mm, bend_radius_mm=a.channel.min_bend_radius_mm,
                  printed_on_side=entry != exit_, layer_mm=ABS_LAYER_MM, pins=pins)
    if a.labels.enabled:
        side = (link.width_mm - f.width_mm) / 2 - a.fit.width_clearance_mm - a.labels.depth_mm
        if side < wall:
            raise DesignError("assembly.labels.depth_mm", (
                f"leaves {side:.3g} mm beside the flexure pocket, thinner than checks.min_wall_mm = {wall:g}"))
        values["label"] = layout.link_label(index, link.length_mm, link.height_mm, link.width_mm,
                                            a.labels.depth_mm)
    r = tendon.channel_diameter_mm / 2
    if index == 0:
        reach = pins.inset_mm + pins.diameter_mm / 2 if pins is not None else 0.0
        values["mount"] = layout.base_mount(
            a.mount.screw, a.mount.count, a.mount.spacing_mm, a.mount.plate_mm, link.length_mm,
            link.height_mm, link.width_mm, pocket_depth, entry, tendon.offset_mm, r,
            a.labels.depth_mm if a.labels.enabled else 0.0, reach, wall)
        values["exit_guide"] = layout.exit_guide(a.mount.exit_radius_mm, link.height_mm, tendon.offset_mm, r, wall)
    if index == n:
        knot = a.tip.termination is Termination.KNOT
        size = a.knot_diameter_mm(tendon.diameter_mm) if knot else a.tip.crimp_diameter_mm
        diameter, depth, offset, radius = layout.termination(
            knot, size, a.tip.crimp_length_mm, link.length_mm, link.height_mm, link.width_mm, tendon.offset_mm,
            pocket_depth, a.channel.min_bend_radius_mm, tendon.channel_diameter_mm, tendon.diameter_mm,
            ABS_LAYER_MM, wall)
        values.update(anchor_diameter_mm=diameter, anchor_depth_mm=depth, exit_offset_mm=offset,
                      bend_radius_mm=radius)
    return values


def check_crossing(shape_values: dict, stem: str, min_wall_mm: float) -> None:
    """Refuse a crossing channel that cannot be smooth, or comes closer than ``min_wall_mm`` to a pocket.

    The smallest radius is what the design asks; the message gives the
    largest that fits this link, by 40 halvings of the yes/no test (scipy's
    root finders need a signed function, and :func:`channel_fits` gives none).
    """
    def passes(values: dict) -> bool:
        probe = _Probe(**values)
        return channel_fits(probe) and channel_pocket_wall_mm(probe) >= min_wall_mm

    if passes(shape_values):
        return
    probe = _Probe(**shape_values)
    radius = probe.bend_radius_mm
    low, high = 0.0, radius
    for _ in range(40):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if passes({**shape_values, "bend_radius_mm": middle}) else (low, middle)
    best = f"at most {math.floor(low * 100) / 100:g} mm fits" if low > 0.01 else "none fits"
    raise DesignError("assembly.channel.min_bend_radius_mm", (
        f"{stem}'s crossing channel cannot bend at {radius:g} mm and keep checks.min_wall_mm = "
        f"{min_wall_mm:g} from the flexure pockets: {best} (or lengthen module.link.length_mm)"))


@dataclass(frozen=True)
class _Probe:
    """The few LinkShape fields a channel path needs, without LinkShape's own checks."""

    length_mm: float
    tendon_offset_mm: float
    entry_side: int
    exit_side: int
    pocket_depth_mm: float
    channel_end_x_mm: float
    chamfer_mm: float
    channel_diameter_mm: float
    bend_radius_mm: float
    pocket_half_y_mm: float
    exit_y_mm: float
    has_proximal_pocket = has_distal_pocket = True  # a crossing link sits between two flexures

    @property
    def pocket_half_mm(self) -> tuple[float, float]:
        """The pocket's half-height (the bending plane's y) as LinkShape gives it first."""
        return self.pocket_half_y_mm, math.nan


def probe_values(s: dict) -> dict:
    """What :func:`check_crossing` needs of a link's LinkShape fields."""
    depth = s["tab_mm"] + s["depth_clearance_mm"]
    return dict(length_mm=s["length_mm"], tendon_offset_mm=s["tendon_offset_mm"], entry_side=s["entry_side"],
                exit_side=s["exit_side"], pocket_depth_mm=depth, channel_end_x_mm=s["length_mm"],
                chamfer_mm=s["chamfer_mm"], channel_diameter_mm=s["channel_diameter_mm"],
                bend_radius_mm=s["bend_radius_mm"],
                pocket_half_y_mm=s["flexure_thickness_mm"] / 2 + s["thickness_clearance_mm"],
                exit_y_mm=s["exit_side"] * s["tendon_offset_mm"])


def flexure_features(design: Design, finger: FingerSpec, joint: int, infill_pct: float) -> dict:
    """The assembly fields of joint ``joint``'s flexure: its pin holes and its two labels."""
    a = design.assembly
    f = finger.modules[joint - 1].flexure
    pins = _pins(a, finger, design.min_wall_mm)
    if a.labels.enabled and not a.labels.depth_mm <= f.thickness_mm / 2:
        raise DesignError("assembly.labels.depth_mm", (
            f"{a.labels.depth_mm:g} mm is deeper than half of joint {joint}'s {f.thickness_mm:g} mm "
            "flexure: the label would cut its tab apart (a shallower depth, or labels: "
            "{enabled: false})"))
    labels = layout.flexure_labels(joint, infill_pct, f.length_mm, f.tab_mm, f.thickness_mm, f.width_mm,
                                   pins, a.labels.depth_mm) if a.labels.enabled else ()
    return dict(pins=pins, labels=labels)


#: the coupon's free length (it does not bend: only its tabs are tested) and its pocket block's
#: length past the pocket
COUPON_FREE_MM, COUPON_BLOCK_MM = 3.0, 3.0


def coupon_shapes(design: Design, finger: FingerSpec) -> tuple[LinkShape, FlexureShape]:
    """The fit-test pair at the design's clearances: a pocket block as the links print, and a short tab."""
    a = design.assembly
    f, t, link = finger.modules[0].flexure, finger.modules[0].tendon, finger.base_link
    pins = _pins(a, finger, design.min_wall_mm)
    block = LinkShape(
        length_mm=f.tab_mm + a.fit.depth_clearance_mm + COUPON_BLOCK_MM, height_mm=link.height_mm,
        width_mm=link.width_mm, flexure_thickness_mm=f.thickness_mm, flexure_width_mm=f.width_mm,
        tab_mm=f.tab_mm, pocket_clearance_mm=a.fit.width_clearance_mm, tendon_offset_mm=t.offset_mm,
        channel_diameter_mm=t.channel_diameter_mm, chamfer_mm=t.chamfer_mm, entry_side=1, exit_side=1,
        has_proximal_pocket=True, has_distal_pocket=False,
        thickness_clearance_mm=a.fit.thickness_clearance_mm, depth_clearance_mm=a.fit.depth_clearance_mm,
        layer_mm=ABS_LAYER_MM, pins=pins)
    tab = FlexureShape(length_mm=COUPON_FREE_MM, tab_mm=f.tab_mm, thickness_mm=f.thickness_mm,
                       width_mm=f.width_mm, pins=pins)
    return block, tab


# ---------------------------------------------------------------- play

@dataclass(frozen=True)
class JointPlay:
    """The fit's angular play per joint, and the fingertip displacement it allows.

    The ``pin_limit`` figures are the most the pins allow whatever the slot's
    thickness clearance comes out as printed (None without pins).
    """

    per_joint_rad: tuple[float, ...]
    tip_at_rest_mm: float
    tip_at_full_force_mm: float
    pin_limit_per_joint_rad: tuple[float, ...] | None = None
    pin_limit_tip_at_rest_mm: float | None = None
    pin_limit_tip_at_full_force_mm: float | None = None


#: a slot this loose (per side) rocks more than any pin allows: the pin-limited play
LOOSE_SLOT_MM = 1.0


def joint_play(links: Sequence[LinkShape], flexure_thickness_mm: float, chain: Chain,
               rest_rad: np.ndarray, full_rad: np.ndarray) -> JointPlay:
    """Each joint's play (the sum over its two pockets, :func:`pocket_play_rad`), and its worst tip motion.

    A pocket's play turns everything distal to it about the pocket's middle;
    the fingertip moves by ``θ_k × |tip - c_k|`` for pocket ``k`` at ``c_k``.
    The worst case, every pocket at its limit in the sense that adds up, is
    ``max over directions u of Σ θ_k |u · perp(tip - c_k)|`` (a 2-D support
    function, maximised on a fine grid of directions).
    """
    def pockets(clearance: float | None):
        plays, out = [], []
        for i in range(len(links) - 1):
            proximal, distal = links[i], links[i + 1]
            both = [_pocket_play(proximal, flexure_thickness_mm, clearance),
                    _pocket_play(distal, flexure_thickness_mm, clearance)]
            plays.append(float(sum(both)))
            out.append((i, proximal.length_mm - proximal.pocket_depth_mm / 2, both[0]))
            out.append((i + 1, distal.pocket_depth_mm / 2, both[1]))
        return tuple(plays), out

    base = links[0].length_mm
    plays, nominal = pockets(None)
    limit = dict()
    if all(link.pins is not None for link in links):
        limits, loose = pockets(LOOSE_SLOT_MM)
        limit = dict(pin_limit_per_joint_rad=limits,
                     pin_limit_tip_at_rest_mm=_tip_shift_mm(chain, rest_rad, loose, base),
                     pin_limit_tip_at_full_force_mm=_tip_shift_mm(chain, full_rad, loose, base))
    return JointPlay(plays, _tip_shift_mm(chain, rest_rad, nominal, base),
                     _tip_shift_mm(chain, full_rad, nominal, base), **limit)


def pocket_plays_rad(design: Design, finger: FingerSpec) -> np.ndarray:
    """Per joint, the play of one of its flexure's tabs in its pocket (:func:`pocket_play_rad`: the
    fit's thickness clearance, held by the cross pin), before any part is planned; the tolerance
    analysis samples each pocket within it."""
    a, f = design.assembly, finger.modules[0].flexure
    pins = _pins(a, finger, design.min_wall_mm)
    return np.array([pocket_play_rad(a.fit.thickness_clearance_mm, f.thickness_mm, f.tab_mm, pins,
                                     m.link.height_mm) for m in finger.modules])


def _pocket_play(link: LinkShape, flexure_thickness_mm: float, clearance_mm: float | None = None) -> float:
    clearance = link.thickness_fit_mm if clearance_mm is None else clearance_mm
    return pocket_play_rad(clearance, flexure_thickness_mm, link.tab_mm, link.pins, link.height_mm)


def _tip_shift_mm(chain: Chain, angle_rad: np.ndarray, pockets, base_length_mm: float) -> float:
    """Worst fingertip displacement when each pocket ``(link, x in its frame, play)`` turns by its play.

    Chain points: 0 the origin (the base's distal face), ``2k - 1`` link k's
    proximal face, with link k's heading there.
    """
    points, heading = chain.poses_mm(np.asarray(angle_rad, dtype=float)[None, :])
    points, heading = points[0], heading[0]
    tip = points[-1]
    arms = []
    for link, x, play in pockets:
        if play <= 0:
            continue
        origin, theta, along = (points[0], 0.0, x - base_length_mm) if link == 0 else \
            (points[2 * link - 1], heading[2 * link - 1], x)
        lever = tip - (origin + along * np.array([math.cos(theta), math.sin(theta)]))
        arms.append(play * np.array([-lever[1], lever[0]]))
    if not arms:
        return 0.0
    directions = np.linspace(0.0, math.pi, 3601)
    u = np.stack([np.cos(directions), np.sin(directions)], axis=1)
    return float(np.max(np.abs(np.array(arms) @ u.T).sum(axis=0)))


# ---------------------------------------------------------------- what the maker gets

#: reading a fingertip's position off a ruler or a 1:1 print, mm
RULER_READING_MM = 1.0
#: how far a printed TPU flexure's stiffness may be from the table's (the ruler check's allowance)
STIFFNESS_TOLERANCE_FRAC = 0.10
PLAY_MODEL = ("pin-retained: per pocket, the least of the tab's rocking in the slot's thickness "
              "clearance and its tilt on the pin; a joint sums its two pockets")


def cut_length_terms(rest_mm: float, travel_mm: float, assembly: AssemblySpec):
    """The tendon's cut length, term by term: rest path, travel, termination, actuator."""
    from .manifest import LengthTerm

    kind = "knot" if assembly.tip.termination is Termination.KNOT else "crimp"
    return (LengthTerm("rest path, base exit to the tip's termination", rest_mm),
            LengthTerm("travel at full force", travel_mm),
            LengthTerm(f"termination ({kind})", assembly.termination_allowance_mm),
            LengthTerm("to the actuator and onto it", assembly.tendon.actuator_allowance_mm))


def ruler_check(solution, play_of) -> object:
    """Three tendon forces, the masses that hang them, and where the fingertip should then be.

    Printed TPU is rarely within STIFFNESS_TOLERANCE_FRAC of its table. Every
    joint off by the same factor is the same as another force (``k q = f J(q)``
    depends on ``f / k``): the tip stays on its path, so that allowance is a
    band along the path (the tips for the stiffness times 0.9 to 1.1). Across
    it, the tolerance adds the ruler's reading, the shift the fit's play allows
    (``play_of(q)``), and each joint off by the factor on its own (in quadrature,
    the part across the path). A softer finger whose links would touch (past the
    statics' range) is left off the band: its tip stops where they touch.
    """
    from .manifest import RulerCheck, RulerPoint
    from .mechanics.statics import equilibrium, solve_joint_angles_rad

    chain, sides = solution.chain, np.array(solution.stiffness.sides, dtype=float)
    k = np.asarray(solution.infill.stiffness_quantised_nmm_per_rad, dtype=float)
    full = float(solution.force_n[-1])
    forces = np.array([full / 3, 2 * full / 3, full])

    def tips(stiffness, f=forces):  # NaN where a changed finger would leave the model's range
        eq = equilibrium(chain, stiffness, sides, f)
        ok = np.all(eq.ok, axis=1)
        return np.where(ok[:, None], chain.tip_pose_mm(np.where(ok[:, None], eq.angle_rad, 0.0))[0],
                        np.nan)

    q = solve_joint_angles_rad(chain, k, sides, forces)
    at = tips(k)
    tol = STIFFNESS_TOLERANCE_FRAC
    band = np.stack([tips(k * factor) for factor in np.linspace(1 - tol, 1 + tol, 9)], axis=1)
    along = at - tips(k, forces * 0.98)  # below the force: its equilibria exist
    normal = np.stack([-along[:, 1], along[:, 0]], axis=1) / np.linalg.norm(along, axis=1, keepdims=True)
    across = np.zeros(len(forces))
    for joint in range(len(k)):
        one = k.copy()
        one[joint] *= 1 + tol
        across += np.nan_to_num(np.einsum("si,si->s", tips(one) - at, normal) ** 2)
    points = tuple(RulerPoint(force_n=float(f), mass_g=float(f / STANDARD_GRAVITY_M_PER_S2 * 1000), fingertip_mm=(float(x), float(y)),
                              tolerance_mm=float(RULER_READING_MM + play_of(qk) + math.sqrt(a)),
                              band_mm=tuple((float(u), float(v)) for u, v in b if np.isfinite(u)))
                   for f, (x, y), qk, a, b in zip(forces, at, q, across, band))
    setup = ("Lay the finger on its side on a smooth table (the numbered faces up), so gravity acts across "
             "the bending plane and does not bend it; clamp the base at the table's edge with its exit "
             "over the edge. Hang each mass from the tendon where it leaves the base (over a smooth edge "
             "or a pulley), or pull that force with a spring scale along the finger's axis. Measure the "
             "middle of the tip's distal face from the origin: the middle of the base's distal face, x "
             "along the straight finger, y toward the side it curls to. Flexures 10 % stiffer or softer "
             "than the table move the tip along its path: it may land anywhere on the band.")
    return RulerCheck(setup=setup, points=points)
