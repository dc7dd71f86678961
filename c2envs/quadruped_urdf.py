"""URDF model of the C2 quadruped: a box body and four cylindrical legs on hip servos.

:func:`quadruped_dimensions` turns a design (six scale factors) into the physical
dimensions and masses; :func:`build_urdf` writes them as a ``yourdfpy.URDF``. Frames
(metres): x forward, y left, z up; the body frame sits at the box centre. Each hip axis is
the body's lateral y axis, placed at mid-height at ``x = +-(L/2 - r)`` (the leg stays within
the body's length) and ``y = +-(W/2 + r)`` (the leg touches the body's side). A leg hangs
along the child frame's -z axis from the hip, so its foot is at ``z = -l`` in that frame. The
joint axis is -y, so that a positive joint angle swings the foot forwards (+x): with that
sign the paper's positive CPG offset X = 0.04 rad makes walk, trot, pace and bound all move
the robot forwards (with +y they move it backwards).

Masses follow from the geometry: each printed part is a solid of density
``material_density * infill``; the servos (mounted in the body) and the electronics are
lumped into the body, whose inertia is that of a uniform solid box of the total body mass.
Legs use the solid-cylinder inertia about their own centre.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import yourdfpy

MORPH_NAMES = (
    "body_length",
    "body_width",
    "front_leg_length",
    "front_leg_radius",
    "rear_leg_length",
    "rear_leg_radius",
)
# Paper's order: left front, right front, left rear (hind), right rear.
LEG_NAMES = ("left_front", "right_front", "left_rear", "right_rear")

NOMINAL_DIMENSIONS: Mapping[str, float] = {
    "body_length": 0.16,
    "body_width": 0.08,
    "body_height": 0.03,
    "front_leg_length": 0.08,
    "front_leg_radius": 0.008,
    "rear_leg_length": 0.08,
    "rear_leg_radius": 0.008,
}

_COLORS = {
    "body": (0.85, 0.85, 0.80, 1.0),
    "front_leg": (0.90, 0.35, 0.15, 1.0),
    "rear_leg": (0.15, 0.45, 0.85, 1.0),
}


@dataclass(frozen=True)
class QuadrupedDimensions:
    """Physical description of one design (metres, kilograms, newton metres, rad/s)."""

    body_length: float
    body_width: float
    body_height: float
    front_leg_length: float
    front_leg_radius: float
    rear_leg_length: float
    rear_leg_radius: float
    body_mass: float  # printed body plus servos and electronics
    front_leg_mass: float  # each
    rear_leg_mass: float  # each
    servo_torque: float
    servo_speed: float
    joint_range: float  # symmetric hip limit, rad

    @property
    def total_mass(self) -> float:
        return self.body_mass + 2 * self.front_leg_mass + 2 * self.rear_leg_mass

    def leg(self, leg: str) -> tuple[float, float, float]:
        """``(length, radius, mass)`` of leg ``leg`` (one of :data:`LEG_NAMES`)."""
        if leg.endswith("front"):
            return self.front_leg_length, self.front_leg_radius, self.front_leg_mass
        return self.rear_leg_length, self.rear_leg_radius, self.rear_leg_mass

    def hip_position(self, leg: str) -> np.ndarray:
        """Hip joint position in the body frame."""
        _, radius, _ = self.leg(leg)
        sx = 1.0 if leg.endswith("front") else -1.0
        sy = 1.0 if leg.startswith("left") else -1.0
        return np.array(
            [sx * (self.body_length / 2 - radius), sy * (self.body_width / 2 + radius), 0.0]
        )

    @property
    def hip_spacing(self) -> float:
        """Distance along the body's x axis from the rear hips to the front hips, m."""
        return float(self.hip_position("left_front")[0] - self.hip_position("left_rear")[0])

    def rest_pitch(self, neutral: float = 0.0) -> float:
        """Body pitch (rad, positive nose down) with all four feet on level ground and every
        hip at angle ``neutral`` (0: legs perpendicular to the body)."""
        dl = self.rear_leg_length - self.front_leg_length
        # Feet level: (s + (l_f - l_r) sin n) sin p = (l_r - l_f) cos n cos p.
        return math.atan2(dl * math.cos(neutral), self.hip_spacing - dl * math.sin(neutral))

    def level_pitch(self, max_pitch: float = math.pi / 2) -> float:
        """Rest pitch with vertical legs (hip angle = pitch, so ``sin p = (l_r - l_f) / s``),
        clipped to ``+-max_pitch``; with the clip active the legs are not quite vertical."""
        ratio = (self.rear_leg_length - self.front_leg_length) / self.hip_spacing
        return float(np.clip(math.asin(float(np.clip(ratio, -1.0, 1.0))), -max_pitch, max_pitch))

    def lowest_point(self, pitch: float, neutral: float = 0.0) -> float:
        """Height of the robot's lowest point below the body origin, every hip at angle
        ``neutral`` and the body pitched by ``pitch``: the min over the body box corners and
        the foot rims."""
        points = [
            (sx * self.body_length / 2, sz * self.body_height / 2)
            for sx in (-1, 1)
            for sz in (-1, 1)
        ]
        sin_n, cos_n = math.sin(neutral), math.cos(neutral)
        for leg in ("left_front", "left_rear"):
            length, radius, _ = self.leg(leg)
            # Foot centre at angle ``neutral`` forwards of the body's -z; rims across the leg.
            foot_x = self.hip_position(leg)[0] + length * sin_n
            foot_z = -length * cos_n
            points += [
                (foot_x + side * radius * cos_n, foot_z + side * radius * sin_n) for side in (-1, 1)
            ]
        # z after a rotation by ``pitch`` about y: z' = -x sin(pitch) + z cos(pitch)
        return -min(-x * math.sin(pitch) + z * math.cos(pitch) for x, z in points)


# The default robot's mass model and servos (MG90S), shared by the env's constructor.
PLA_DENSITY = 1240.0  # kg/m^3
PLA_INFILL = 0.2
FIXED_BODY_MASS = 0.1066  # kg: 4 servos, Arduino Nano, two 14500 cells, two boost converters
SERVO_TORQUE = 0.22  # N m
SERVO_SPEED = 10.5  # rad/s
JOINT_RANGE = np.pi / 2  # rad


def quadruped_dimensions(
    morph: Sequence[float] | np.ndarray,
    nominal: Mapping[str, float] = NOMINAL_DIMENSIONS,
    *,
    material_density: float = PLA_DENSITY,
    infill: float = PLA_INFILL,
    fixed_body_mass: float = FIXED_BODY_MASS,
    servo_torque: float = SERVO_TORQUE,
    servo_speed: float = SERVO_SPEED,
    joint_range: float = JOINT_RANGE,
) -> QuadrupedDimensions:
    """Dimensions and masses of the design ``morph`` (scale factors in ``MORPH_NAMES`` order)."""
    scale = dict(zip(MORPH_NAMES, np.asarray(morph, dtype=np.float64), strict=True))
    size = {name: float(nominal[name] * scale[name]) for name in MORPH_NAMES}
    rho = material_density * infill
    body_pla = rho * size["body_length"] * size["body_width"] * nominal["body_height"]

    def leg_mass(prefix: str) -> float:
        return rho * np.pi * size[f"{prefix}_leg_radius"] ** 2 * size[f"{prefix}_leg_length"]

    return QuadrupedDimensions(
        body_length=size["body_length"],
        body_width=size["body_width"],
        body_height=float(nominal["body_height"]),
        front_leg_length=size["front_leg_length"],
        front_leg_radius=size["front_leg_radius"],
        rear_leg_length=size["rear_leg_length"],
        rear_leg_radius=size["rear_leg_radius"],
        body_mass=float(body_pla + fixed_body_mass),
        front_leg_mass=float(leg_mass("front")),
        rear_leg_mass=float(leg_mass("rear")),
        servo_torque=float(servo_torque),
        servo_speed=float(servo_speed),
        joint_range=float(joint_range),
    )


def box_inertia(mass: float, size: Sequence[float]) -> np.ndarray:
    """Inertia of a uniform solid box about its centre."""
    x, y, z = size
    return np.diag([y * y + z * z, x * x + z * z, x * x + y * y]) * mass / 12.0


def cylinder_inertia(mass: float, radius: float, length: float) -> np.ndarray:
    """Inertia of a uniform solid cylinder (axis z) about its centre."""
    side = mass * (3 * radius * radius + length * length) / 12.0
    return np.diag([side, side, mass * radius * radius / 2.0])


def _translation(xyz: Sequence[float]) -> np.ndarray:
    tf = np.eye(4)
    tf[:3, 3] = xyz
    return tf


def build_urdf(dims: QuadrupedDimensions, name: str = "c2_quadruped") -> yourdfpy.URDF:
    """The robot as a ``yourdfpy.URDF`` (no meshes: boxes and cylinders only)."""
    materials = {
        key: yourdfpy.Material(name=key, color=yourdfpy.Color(rgba=np.array(rgba)))
        for key, rgba in _COLORS.items()
    }
    body_size = np.array([dims.body_length, dims.body_width, dims.body_height])
    body_geometry = yourdfpy.Geometry(box=yourdfpy.Box(size=body_size))
    links = [
        yourdfpy.Link(
            name="body",
            inertial=yourdfpy.Inertial(
                origin=np.eye(4),
                mass=dims.body_mass,
                inertia=box_inertia(dims.body_mass, body_size),
            ),
            visuals=[
                yourdfpy.Visual(
                    name="body",
                    origin=np.eye(4),
                    geometry=body_geometry,
                    material=materials["body"],
                )
            ],
            collisions=[yourdfpy.Collision(name="body", origin=np.eye(4), geometry=body_geometry)],
        )
    ]
    joints = []
    for leg in LEG_NAMES:
        length, radius, mass = dims.leg(leg)
        centre = _translation([0.0, 0.0, -length / 2])
        geometry = yourdfpy.Geometry(cylinder=yourdfpy.Cylinder(radius=radius, length=length))
        material = materials["front_leg" if leg.endswith("front") else "rear_leg"]
        links.append(
            yourdfpy.Link(
                name=f"{leg}_leg",
                inertial=yourdfpy.Inertial(
                    origin=centre, mass=mass, inertia=cylinder_inertia(mass, radius, length)
                ),
                visuals=[
                    yourdfpy.Visual(
                        name=f"{leg}_leg", origin=centre, geometry=geometry, material=material
                    )
                ],
                collisions=[
                    yourdfpy.Collision(name=f"{leg}_leg", origin=centre, geometry=geometry)
                ],
            )
        )
        joints.append(
            yourdfpy.Joint(
                name=f"{leg}_hip",
                type="revolute",
                parent="body",
                child=f"{leg}_leg",
                origin=_translation(dims.hip_position(leg)),
                axis=np.array([0.0, -1.0, 0.0]),
                limit=yourdfpy.Limit(
                    effort=dims.servo_torque,
                    velocity=dims.servo_speed,
                    lower=-dims.joint_range,
                    upper=dims.joint_range,
                ),
            )
        )
    robot = yourdfpy.Robot(
        name=name, links=links, joints=joints, materials=list(materials.values())
    )
    return yourdfpy.URDF(robot=robot, build_scene_graph=False, load_meshes=False)
