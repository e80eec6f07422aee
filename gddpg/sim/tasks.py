"""The assembly tasks: one parametrized builder for every part/hole pair.

Each task is a :class:`TaskGeometry` (the held part and the fixture it goes
into, both made of MuJoCo primitives, because MuJoCo collides meshes by their
convex hull and would fill a hole in). :func:`build_model` mounts the part on
the UR5's tool (``assets/ur5.xml``), places the fixture on a mocap body so the
true hole can move from episode to episode, and returns the compiled model.

Frames. The fixture frame has its origin at the centre of the hole's top
opening, z up. The part frame (site ``part``) sits at the centre of the
part's leading face with the same orientation as the fixture frame when the
part is seated; seated means the part frame is at ``(0, 0, -depth)`` in the
fixture frame. Sizes are in metres.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from gddpg.validation import check_choice, check_number

ASSETS = Path(__file__).resolve().parents[2] / "assets"  # the repository's (this file is gddpg/sim/tasks.py)
if not (ASSETS / "ur5.xml").exists():  # installed as a wheel: assets ship inside the package
    ASSETS = Path(__file__).resolve().parents[1] / "assets"

# 2x2 Lego brick (LEGO unit dimensions): 15.8 mm square, 9.6 mm tall, studs 4.8 mm x 1.7 mm.
LEGO_PITCH = 0.008
LEGO_WIDTH_2 = 0.0158
LEGO_WIDTH_4 = 0.0318
LEGO_HEIGHT = 0.0096
LEGO_MASS_2X2 = 0.0023  # kg, a real 2x2 brick

STICK_LENGTH = 0.06  # the 3D-printed stick between the sensor and the part
STICK_RADIUS = 0.005
STICK_MASS = 0.03

PART_RGBA = "0.85 0.10 0.10 1"  # Lego red; the meshcat tests look for it
FIXTURE_RGBA = "0.20 0.35 0.75 1"
NOMINAL_HOLE_POS = (0.45, 0.10, 0.05)  # fixture frame origin in the world (m)


@dataclass(frozen=True)
class Prim:
    """One primitive geom: ``kind`` is a MuJoCo geom type, ``size`` its MuJoCo size."""

    kind: str
    size: tuple[float, ...]
    pos: tuple[float, float, float]
    collide: bool = True
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class TaskGeometry:
    """Part and fixture of one task, in the part and fixture frames."""

    name: str
    part: list[Prim]  # part frame: leading face at z = 0, the part extends to +z
    part_height: float  # part extent along z (the tool stick starts there)
    part_mass: float
    fixture: list[Prim]  # fixture frame
    depth: float  # travel below the opening to be seated
    hole_half_width: float  # smallest half-width of the opening (bounds hole_offset)
    target_points: np.ndarray = field(repr=False)  # (P, 3) cost points, part frame
    stages: tuple[float, ...] = ()  # depths of successive shape matches (U-joint: two)


def box(half: tuple[float, float, float], pos: tuple[float, float, float], collide: bool = True) -> Prim:
    return Prim("box", tuple(float(h) for h in half), tuple(float(p) for p in pos), collide)


def plate_with_pockets(
    outer: tuple[float, float, float, float],
    pockets: list[tuple[float, float, float, float]],
    z_top: float,
    thickness: float,
) -> list[Prim]:
    """Boxes that tile the rectangle ``outer`` = (x0, x1, y0, y1) minus ``pockets``.

    The plate spans z in [z_top - thickness, z_top]. The rectangle is cut at
    every pocket edge; the solid cells of each row are merged into one box.
    """
    xs = sorted({outer[0], outer[1], *(v for p in pockets for v in p[:2])})
    ys = sorted({outer[2], outer[3], *(v for p in pockets for v in p[2:])})
    prims = []
    zc, hz = z_top - thickness / 2, thickness / 2

    def solid(x: float, y: float) -> bool:
        return not any(p[0] < x < p[1] and p[2] < y < p[3] for p in pockets)

    for y0, y1 in zip(ys[:-1], ys[1:]):
        run_start = None
        for i, (x0, x1) in enumerate(zip(xs[:-1], xs[1:])):
            filled = solid((x0 + x1) / 2, (y0 + y1) / 2)
            if filled and run_start is None:
                run_start = x0
            last = i == len(xs) - 2
            if run_start is not None and (not filled or last):
                x_end = x1 if filled else x0
                prims.append(
                    box(((x_end - run_start) / 2, (y1 - y0) / 2, hz), ((x_end + run_start) / 2, (y0 + y1) / 2, zc))
                )
                run_start = None
    return prims


def _rect(hx: float, hy: float, cx: float = 0.0, cy: float = 0.0) -> tuple[float, float, float, float]:
    return (cx - hx, cx + hx, cy - hy, cy + hy)


def _corner_points(hx: float, hy: float) -> np.ndarray:
    # Three non-collinear points on the leading face: centre and two edge midpoints.
    return np.array([[0.0, 0.0, 0.0], [hx, 0.0, 0.0], [0.0, hy, 0.0]])


def _brick(hx: float, hy: float, nx: int, ny: int) -> list[Prim]:
    prims = [box((hx, hy, LEGO_HEIGHT / 2), (0, 0, LEGO_HEIGHT / 2))]
    for i in range(nx):
        for j in range(ny):
            x = (i - (nx - 1) / 2) * LEGO_PITCH
            y = (j - (ny - 1) / 2) * LEGO_PITCH
            prims.append(Prim("cylinder", (0.0024, 0.00085), (x, y, LEGO_HEIGHT + 0.00085), collide=False))
    return prims


def chamfered_rect_hole(
    gx: float, gy: float, wall: float, depth: float, chamfer: float, extra_pockets: list | None = None
) -> list[Prim]:
    """Walls around a rectangular opening of half-widths (gx, gy), with a 45-degree edge break.

    The top ``chamfer`` metres of each inner edge are cut at 45 degrees (an
    edge break, as on a moulded part). In cross-section the wall is a lower
    block up to z = -chamfer, an upper block set back by ``chamfer``, and a
    square rotated 45 degrees centred on the set-back corner, whose only
    volume outside the two blocks is exactly the chamfer's triangle.
    """
    outer = _rect(gx + wall, gy + wall)
    extra = list(extra_pockets or [])
    if chamfer <= 0.0:
        return plate_with_pockets(outer, [_rect(gx, gy), *extra], 0.0, depth)
    c = chamfer
    prims = plate_with_pockets(outer, [_rect(gx, gy), *extra], -c, depth - c)
    prims += plate_with_pockets(outer, [_rect(gx + c, gy + c), *extra], 0.0, c)
    s = c / math.sqrt(2.0)  # half side of the rotated square
    q = math.cos(math.pi / 8), math.sin(math.pi / 8)  # 45 degrees
    for sign in (-1.0, 1.0):
        # edges along y (at x = +-gx): rotate about y; edges along x (at y = +-gy): rotate about x
        prims.append(Prim("box", (s, gy + c, s), (sign * (gx + c), 0.0, -c), True, (q[0], 0.0, q[1], 0.0)))
        prims.append(Prim("box", (gx + c, s, s), (0.0, sign * (gy + c), -c), True, (q[0], q[1], 0.0, 0.0)))
    return prims


def lego(
    nx: int,
    ny: int,
    clearance: float,
    incomplete: bool = False,
    depth: float = 0.006,
    wall: float = 0.012,
    chamfer: float = 2e-5,
) -> TaskGeometry:
    """A Lego brick of nx x ny studs and a rectangular hole ``clearance`` wider than it."""
    hx = (LEGO_WIDTH_4 if nx == 4 else LEGO_WIDTH_2) / 2
    hy = (LEGO_WIDTH_4 if ny == 4 else LEGO_WIDTH_2) / 2
    gx, gy = hx + clearance / 2, hy + clearance / 2
    # incomplete: the +y wall is missing over its +x half
    notch = [(0.0, gx + wall, gy, gy + wall)] if incomplete else []
    fixture = chamfered_rect_hole(gx, gy, wall, depth, chamfer, notch)
    fixture.append(box((gx + wall, gy + wall, 0.005), (0, 0, -depth - 0.005)))  # floor
    name = f"lego-{nx}x{ny}" + ("-incomplete" if incomplete else "")
    mass = LEGO_MASS_2X2 * nx * ny / 4
    return TaskGeometry(
        name, _brick(hx, hy, nx, ny), LEGO_HEIGHT + 0.0017, mass, fixture, depth, min(gx, gy), _corner_points(hx, hy)
    )


def lego_cylinder(clearance: float, depth: float = 0.006, wall: float = 0.012, segments: int = 32) -> TaskGeometry:
    """A cylindrical brick (diameter 15.8 mm) and a round hole made of ``segments`` boxes."""
    r = LEGO_WIDTH_2 / 2
    apothem = r + clearance / 2
    half_len = (apothem + wall) * math.tan(math.pi / segments)
    fixture = []
    for i in range(segments):
        a = 2 * math.pi * i / segments
        c = apothem + wall / 2
        fixture.append(
            Prim(
                "box",
                (wall / 2, half_len, depth / 2),
                (c * math.cos(a), c * math.sin(a), -depth / 2),
                True,
                (math.cos(a / 2), 0.0, 0.0, math.sin(a / 2)),
            )
        )
    fixture.append(box((apothem + wall, apothem + wall, 0.005), (0, 0, -depth - 0.005)))
    part = [
        Prim("cylinder", (r, LEGO_HEIGHT / 2), (0, 0, LEGO_HEIGHT / 2)),
        Prim("cylinder", (0.0024, 0.00085), (0, 0, LEGO_HEIGHT + 0.00085), collide=False),
    ]
    return TaskGeometry(
        "lego-cylinder", part, LEGO_HEIGHT + 0.0017, LEGO_MASS_2X2, fixture, depth, apothem, _corner_points(r, r)
    )


def ujoint(
    clearance: float,
    prong: float = 0.006,
    gap: float = 0.008,
    thick: float = 0.012,
    tongue_height: float = 0.008,
    pocket_depth: float = 0.006,
) -> TaskGeometry:
    """U-shape joint: an inverted U whose two prongs must match the fixture twice.

    First match (depth 0): the gap between the prongs straddles a tongue
    (clearance in x; the tongue is long in y, so y is still free). Second
    match (depth ``tongue_height``): the prong tips enter two pockets in the
    base (clearance in x and y). Seated: prong tips on the pocket floors.
    """
    prong_len = tongue_height + pocket_depth + 0.004
    bar = 0.006
    px = gap / 2 + prong / 2  # prong centre x
    part = [
        box((prong / 2, thick / 2, prong_len / 2), (-px, 0, prong_len / 2)),
        box((prong / 2, thick / 2, prong_len / 2), (px, 0, prong_len / 2)),
        box((gap / 2 + prong, thick / 2, bar / 2), (0, 0, prong_len + bar / 2)),
    ]
    c = clearance / 2
    tongue = box(((gap - clearance) / 2, 2 * thick, tongue_height / 2), (0, 0, -tongue_height / 2))
    pockets = [
        (-px - prong / 2 - c, -px + prong / 2 + c, -thick / 2 - c, thick / 2 + c),
        (px - prong / 2 - c, px + prong / 2 + c, -thick / 2 - c, thick / 2 + c),
    ]
    outer = _rect(px + prong / 2 + 0.012, 2 * thick + 0.004)
    base = plate_with_pockets(outer, pockets, -tongue_height, pocket_depth)
    floor = box(
        ((outer[1] - outer[0]) / 2, (outer[3] - outer[2]) / 2, 0.005), (0, 0, -tongue_height - pocket_depth - 0.005)
    )
    depth = tongue_height + pocket_depth
    # Cost points: the two prong tips and the bar centre's footprint.
    pts = np.array([[-px, 0.0, 0.0], [px, 0.0, 0.0], [0.0, thick / 2, 0.0]])
    return TaskGeometry(
        "ujoint",
        part,
        prong_len + bar,
        0.01,
        [tongue, *base, floor],
        depth,
        (gap - clearance) / 2,
        pts,
        stages=(0.0, tongue_height),
    )


TASKS = ("lego-2x2", "lego-4x2", "lego-4x2-incomplete", "lego-cylinder", "ujoint")


def task_geometry(task: str, clearance: float) -> TaskGeometry:
    """The geometry of ``task`` (one of :data:`TASKS`) at total ``clearance`` (m)."""
    check_choice("task", task, TASKS)
    clearance = check_number("clearance", clearance, 0.0, 0.002, unit=" m")  # a float, from a numpy scalar too
    builders = {
        "lego-2x2": lambda: lego(2, 2, clearance),
        "lego-4x2": lambda: lego(4, 2, clearance),
        "lego-4x2-incomplete": lambda: lego(4, 2, clearance, incomplete=True),
        "lego-cylinder": lambda: lego_cylinder(clearance),
        "ujoint": lambda: ujoint(clearance),
    }
    return builders[task]()


@dataclass(frozen=True)
class ContactParams:
    """Contact parameters of part/fixture contacts (see the platform notes).

    ``solref``: time constant 2x the physics timestep (the smallest MuJoCo
    allows), critically damped. ``solimp``: the impedance starts at 0.3 at
    first touch and reaches 0.99 within 20 micrometres, i.e. a surface that
    yields by a few micrometres (as moulded ABS does) and then is rigid.
    Measured (tests/test_physics.py): penetration stays near 10 micrometres
    while seating at any clearance, and a brick at zero clearance still goes
    in instead of wedging on micro-radian tilts, which a rigid-from-contact
    surface (solimp 0.99 at touch) made it do. Friction 0.4: ABS on ABS.
    """

    solref: tuple[float, float] = (0.002, 1.0)
    solimp: tuple[float, float, float] = (0.3, 0.99, 1e-5)
    friction: tuple[float, float, float] = (0.4, 0.005, 0.0001)


def _fmt(v) -> str:
    return " ".join(f"{float(x):.9g}" for x in v)


def _add_prims(
    parent: ET.Element,
    prims: list[Prim],
    cls: str,
    rgba: str,
    offset: tuple[float, float, float] = (0, 0, 0),
    quat: str | None = None,
) -> None:
    for p in prims:
        pos = np.asarray(p.pos) + np.asarray(offset)
        attrs = {
            "type": p.kind,
            "size": _fmt(p.size),
            "pos": _fmt(pos),
            "class": cls if p.collide else "visual",
            "rgba": rgba,
        }
        if p.quat != (1.0, 0.0, 0.0, 0.0):
            attrs["quat"] = _fmt(p.quat)
        ET.SubElement(parent, "geom", attrs)


def build_model(
    geometry: TaskGeometry, timestep: float = 0.001, contact: ContactParams = ContactParams()
) -> mujoco.MjModel:
    """Compile the UR5 with ``geometry``'s part on its tool and its fixture on the table."""
    root = ET.parse(ASSETS / "ur5.xml").getroot()
    root.set("model", f"ur5-{geometry.name}")
    option = ET.SubElement(
        root,
        "option",
        {
            "timestep": f"{timestep:.9g}",
            "integrator": "implicitfast",
            "cone": "elliptic",
            "impratio": "10",
            "solver": "Newton",
            "tolerance": "1e-10",
            "iterations": "50",
        },
    )
    option.append(ET.Element("flag", {"warmstart": "enable"}))
    default = root.find("default")
    part_cls = ET.SubElement(default, "default", {"class": "part"})
    ET.SubElement(
        part_cls,
        "geom",
        {
            "contype": "1",
            "conaffinity": "2",
            "condim": "4",
            "solref": _fmt(contact.solref),
            "solimp": _fmt(contact.solimp),
            "friction": _fmt(contact.friction),
            "group": "2",
        },
    )
    fix_cls = ET.SubElement(default, "default", {"class": "fixture"})
    ET.SubElement(
        fix_cls,
        "geom",
        {
            "contype": "2",
            "conaffinity": "1",
            "condim": "4",
            "solref": _fmt(contact.solref),
            "solimp": _fmt(contact.solimp),
            "friction": _fmt(contact.friction),
            "group": "2",
        },
    )
    vis_cls = ET.SubElement(default, "default", {"class": "visual"})
    ET.SubElement(vis_cls, "geom", {"contype": "0", "conaffinity": "0", "group": "1"})

    tool = root.find(".//body[@name='tool']")
    ET.SubElement(
        tool,
        "geom",
        {
            "type": "cylinder",
            "size": _fmt((STICK_RADIUS, STICK_LENGTH / 2)),
            "pos": _fmt((0, 0, STICK_LENGTH / 2)),
            "class": "part",
            "mass": f"{STICK_MASS}",
            "rgba": "0.9 0.9 0.85 1",
        },
    )
    # The part hangs below the stick, flipped: part frame z (into the part) = tool -z.
    part = ET.SubElement(
        tool,
        "body",
        {"name": "part", "pos": _fmt((0, 0, STICK_LENGTH + geometry.part_height)), "quat": "0 1 0 0", "gravcomp": "1"},
    )
    mass_each = geometry.part_mass / max(1, sum(p.collide for p in geometry.part))
    for p in geometry.part:
        attrs = {
            "type": p.kind,
            "size": _fmt(p.size),
            "pos": _fmt(p.pos),
            "class": "part" if p.collide else "visual",
            "rgba": PART_RGBA,
            "mass": f"{mass_each if p.collide else 0.0:.9g}",
        }
        ET.SubElement(part, "geom", attrs)
    ET.SubElement(part, "site", {"name": "part", "size": "0.002", "rgba": "1 1 0 1"})
    for i, pt in enumerate(geometry.target_points):
        ET.SubElement(
            part, "site", {"name": f"point{i}", "pos": _fmt(pt), "size": "0.001", "rgba": "0 1 0 1", "group": "3"}
        )

    world = root.find("worldbody")
    ET.SubElement(world, "light", {"pos": "0.4 0.1 1.5", "dir": "0 0 -1", "directional": "true"})
    # the table collides like the fixture (as rigid), not with MuJoCo's default mm-soft contact
    ET.SubElement(
        world,
        "geom",
        {"name": "table", "type": "plane", "size": "1 1 0.01", "rgba": "0.85 0.82 0.75 1", "class": "fixture"},
    )
    stand_h = NOMINAL_HOLE_POS[2] - geometry.depth - 0.01
    fixture = ET.SubElement(world, "body", {"name": "fixture", "pos": _fmt(NOMINAL_HOLE_POS), "mocap": "true"})
    _add_prims(fixture, geometry.fixture, "fixture", FIXTURE_RGBA)
    ET.SubElement(
        fixture,
        "geom",
        {
            "type": "box",
            "size": _fmt((0.03, 0.03, stand_h / 2)),
            "pos": _fmt((0, 0, -geometry.depth - 0.01 - stand_h / 2)),
            "class": "visual",
            "rgba": "0.4 0.4 0.45 1",
        },
    )
    ET.SubElement(fixture, "site", {"name": "hole", "size": "0.002", "rgba": "0 0 1 1", "group": "3"})
    return mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))
