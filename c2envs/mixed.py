"""Mixed design spaces: limbs from a stepped catalogue of parts, motors from a vendor's list.

``C2HalfCheetahMixed-v0`` and ``C2AntMixed-v0`` are :mod:`c2envs.half_cheetah` and
:mod:`c2envs.ant` whose leg segments come in steps of 0.1 from 0.5 to 1.5 times the stock
length (11 printable lengths each) and whose joints each take one motor of the catalogue
:data:`MOTORS`. ``C2QuadrupedMixed-v0`` is :mod:`c2envs.quadruped` whose leg lengths come in
steps of 0.1 and whose four hips share one hobby servo model from :data:`SERVOS`.

The motor catalogue is stated as factors on the stock model, so one catalogue fits every
MuJoCo robot (HalfCheetah's gears are 120, 90, 60, 120, 60 and 30, Ant's all 150):

========  ====  ====  ==========================================================
choice    gear  mass  reading
========  ====  ====  ==========================================================
light     0.6   0.8   a smaller motor: 60 % of the stock torque, the limb 20 % lighter
stock     1.0   1.0   the stock model's motor (the default: the stock robot)
strong    1.5   1.3   a larger motor: 150 % of the torque, the limb 30 % heavier
========  ====  ====  ==========================================================

``gear`` multiplies the actuator's gear (torque per unit of control; the control range stays
``[-1, 1]``, so the action space is the same for every design) and ``mass`` the mass and
inertia of the body the joint moves, where the motor sits. The numbers follow how geared
motors scale: continuous torque grows about in proportion to the motor's mass (a roughly
constant torque density), and the motor is only part of a limb, so the limb's mass moves
less than the torque (a 1.5x motor in a limb that is about half motor: 1 + 0.5 * 0.5 = 1.25,
rounded up for the larger gearbox). Stronger is therefore not free: the heavier limbs cost
the torso and the other joints.

The design vector (and the observation's last entries) lists the stepped lengths, then the
motors as catalogue indices (0 light, 1 stock, 2 strong; see
:class:`~c2envs.morphology.DesignVariable` for why an index). ``morph_space`` is a
:class:`~c2envs.morphology.MixedBox`.
"""

from __future__ import annotations

from typing import Any

from c2envs.ant import _LEGS
from c2envs.ant import C2AntEnv as _C2AntEnv
from c2envs.half_cheetah import C2HalfCheetahEnv as _C2HalfCheetahEnv
from c2envs.morph_spec import MorphSpec
from c2envs.morphology import DesignVariable, MorphLike
from c2envs.quadruped import C2QuadrupedEnv as _C2QuadrupedEnv
from c2envs.quadruped_urdf import quadruped_dimensions

#: The stepped grid of the limbs: 0.5, 0.6, ..., 1.5 times the stock length.
LIMB_GRID = {"bounds": [0.5, 1.5], "step": 0.1}

#: The motor catalogue of the MuJoCo mixed envs (factors on the stock gear and limb mass).
MOTORS = (
    {"name": "light", "gear": 0.6, "mass": 0.8},
    {"name": "stock", "gear": 1.0, "mass": 1.0},
    {"name": "strong", "gear": 1.5, "mass": 1.3},
)


def _motor(*actuators: str) -> dict[str, Any]:
    return {"actuators": list(actuators), "choices": list(MOTORS), "default": "stock"}


_CHEETAH_SEGMENTS = {
    "back_thigh": ("bthigh", "bshin"),
    "back_shin": ("bshin", "bfoot"),
    "back_foot": ("bfoot", None),
    "front_thigh": ("fthigh", "fshin"),
    "front_shin": ("fshin", "ffoot"),
    "front_foot": ("ffoot", None),
}

#: HalfCheetah: six stepped segments, then a motor for each of the six joints.
HALF_CHEETAH_SPEC = MorphSpec.from_dict(
    {
        **{
            name: {"capsules": [geom], **({"bodies": [child]} if child else {}), **LIMB_GRID}
            for name, (geom, child) in _CHEETAH_SEGMENTS.items()
        },
        **{f"{name}_motor": _motor(geom) for name, (geom, _) in _CHEETAH_SEGMENTS.items()},
    }
)

_ANT_JOINTS = {
    "front_left": ("hip_1", "ankle_1"),
    "front_right": ("hip_2", "ankle_2"),
    "back_left": ("hip_3", "ankle_3"),
    "back_right": ("hip_4", "ankle_4"),
}

#: Ant: eight stepped segments, then one motor model per leg (its hip and its ankle).
ANT_SPEC = MorphSpec.from_dict(
    {
        **{
            name: {**table, **LIMB_GRID}
            for leg, (thigh, shin, ankle) in _LEGS.items()
            for name, table in (
                (f"{leg}_thigh", {"capsules": [thigh], "joints": [ankle]}),
                (f"{leg}_shin", {"capsules": [shin]}),
            )
        },
        **{f"{leg}_motor": _motor(*joints) for leg, joints in _ANT_JOINTS.items()},
    }
)


class C2HalfCheetahMixedEnv(_C2HalfCheetahEnv):
    r"""
    ## Description
    :class:`~c2envs.half_cheetah.C2HalfCheetahEnv` with a mixed design space: each of the six
    leg segments is 0.5, 0.6, ..., 1.5 times its stock length, and each of the six joints
    takes a motor of the catalogue :data:`c2envs.mixed.MOTORS` (light, stock, strong).

    ## Design Parameters
    12 numbers (``morph_space``, a :class:`~c2envs.morphology.MixedBox`):

    | Num  | Name                 | Kind        | Allowed values                | Default |
    |------|----------------------|-------------|-------------------------------|---------|
    | 0-5  | `back_thigh` ... `front_foot` | stepped | 0.5 to 1.5 in steps of 0.1 | 1 |
    | 6-11 | `back_thigh_motor` ... `front_foot_motor` | categorical | 0 light, 1 stock, 2 strong | 1 |

    A motor multiplies its joint's gear (stock 120, 90, 60, 120, 60, 30) by 0.6, 1 or 1.5 and
    the mass of the segment it drives by 0.8, 1 or 1.3. The default design is the stock
    robot, whose compiled model is HalfCheetah-v5's bit for bit. A design off the grid or a
    motor index that is not 0, 1 or 2 raises ``ValueError``.

    ## Observation Space
    HalfCheetah-v5's 17 numbers, then the 12 of the design: `Box(-Inf, Inf, (29,), float64)`.

    ## Version History
    * v0: Initial version.
    """

    morph_spec = HALF_CHEETAH_SPEC


class C2AntMixedEnv(_C2AntEnv):
    r"""
    ## Description
    :class:`~c2envs.ant.C2AntEnv` with a mixed design space: each of the eight leg segments
    is 0.5, 0.6, ..., 1.5 times its stock length, and each leg takes one motor model of the
    catalogue :data:`c2envs.mixed.MOTORS` for its hip and its ankle.

    ## Design Parameters
    12 numbers (``morph_space``, a :class:`~c2envs.morphology.MixedBox`):

    | Num  | Name                          | Kind        | Allowed values             | Default |
    |------|-------------------------------|-------------|----------------------------|---------|
    | 0-7  | `front_left_thigh` ... `back_right_shin` | stepped | 0.5 to 1.5 in steps of 0.1 | 1 |
    | 8-11 | `front_left_motor` ... `back_right_motor` | categorical | 0 light, 1 stock, 2 strong | 1 |

    A motor multiplies the gear of its leg's hip and ankle (stock 150) by 0.6, 1 or 1.5 and
    the mass of the bodies they move by 0.8, 1 or 1.3.

    ## Observation Space
    Ant-v5's 105 numbers, then the 12 of the design: `Box(-Inf, Inf, (117,), float64)`.

    ## Version History
    * v0: Initial version.
    """

    morph_spec = ANT_SPEC


#: Hobby servos for the quadruped's hips, weakest first: stall torque (N m), no-load speed
#: (rad/s) and mass (kg) of one servo, from the vendors' data sheets (rounded). The stock
#: quadruped's servo is the MG90S (0.22 N m, 10.5 rad/s, 13.4 g; c2envs.quadruped_urdf).
SERVOS = (
    {"name": "SG90", "torque": 0.18, "speed": 10.5, "mass": 0.009},  # 1.8 kgf cm, 0.1 s/60 deg
    {"name": "MG90S", "torque": 0.22, "speed": 10.5, "mass": 0.0134},  # the stock servo
    {"name": "MG996R", "torque": 1.08, "speed": 7.5, "mass": 0.055},  # 11 kgf cm, 0.14 s/60 deg
)
_STOCK_SERVO = SERVOS[1]
_SERVO_COUNT = 4


class C2QuadrupedMixedEnv(_C2QuadrupedEnv):
    r"""
    ## Description
    :class:`~c2envs.quadruped.C2QuadrupedEnv` with a mixed design space: its leg dimensions
    come in steps of 0.1 from 0.5 to 1.5 times the nominal ones, and its four hip servos are
    one model from the catalogue :data:`c2envs.mixed.SERVOS`.

    ## Design Parameters
    The quadruped's parameters (stepped), then ``servo`` (categorical):

    | Name    | Kind        | Allowed values                                   | Default |
    |---------|-------------|--------------------------------------------------|---------|
    | (legs)  | stepped     | 0.5 to 1.5 in steps of 0.1                       | 1       |
    | `servo` | categorical | 0 SG90 (0.18 N m, 9 g), 1 MG90S (0.22 N m, 13.4 g), 2 MG996R (1.08 N m, 55 g) | 1 |

    The servo sets the motors' stall torque and speed, and its mass, four times, replaces
    the stock servos' in the body (four MG996R add 166 g to a body of about 107 g fixed
    mass): on a robot that weighs a few hundred grams the choice matters, five times the
    torque against a much heavier body. The default design is the stock robot.
    ``servo_torque`` and ``servo_speed`` are taken from the catalogue (arguments of the same
    name are refused).

    ## Version History
    * v0: Initial version.
    """

    def __init__(self, morph: MorphLike | None = None, **kwargs: Any) -> None:
        for taken in ("servo_torque", "servo_speed"):
            if taken in kwargs:
                raise ValueError(
                    f"{taken} comes from the servo catalogue (design parameter 'servo') in "
                    "C2QuadrupedMixed-v0; drop the argument"
                )
        super().__init__(morph, **kwargs)

    def _init_morphology(self, names: Any, morph: Any = None, **kwargs: Any) -> None:
        variables = [DesignVariable(n, "stepped", 0.5, 1.5, 0.1) for n in names]
        variables.append(
            DesignVariable(
                "servo", "categorical", choices=tuple(s["name"] for s in SERVOS), default=1.0
            )
        )
        kwargs.pop("variables", None)
        super()._init_morphology((*names, "servo"), morph, variables=variables, **kwargs)

    @property
    def servo(self) -> dict[str, Any]:
        """The catalogue entry of the active design's servo."""
        return SERVOS[int(round(self._morph[-1]))]

    @property
    def dimensions(self) -> Any:
        servo = self.servo
        model = dict(self._mass_model)
        model["servo_torque"] = servo["torque"]
        model["servo_speed"] = servo["speed"]
        model["fixed_body_mass"] = model["fixed_body_mass"] + _SERVO_COUNT * (
            servo["mass"] - _STOCK_SERVO["mass"]
        )
        return quadruped_dimensions(self._morph[:-1], self._nominal, **model)
