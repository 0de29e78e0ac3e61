"""Problem-file sections of the closed loop: the true plant, its wind and sensors, the MPC.

``plant:`` says how the simulated crane differs from the controller's model (``crane:`` and
``motors:`` of the file are the controller's), what wind blows on the load and what the
sensors deliver; ``mpc:`` is the receding-horizon controller and its estimator. Like
:mod:`.schema`, every numeric field carries its unit, meaning and constraint in its metadata.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

__all__ = [
    "CraneOverrides",
    "Estimator",
    "Gust",
    "Mpc",
    "MotorOverrides",
    "MpcWeights",
    "Operator",
    "Plant",
    "Sensor",
    "Sensors",
]


def _num(unit: str, doc: str, check: str | None = "positive", default: Any = None) -> Any:
    """A numeric field with its unit, meaning and constraint (a key of ``schema.CHECKS``)."""
    return field(default=default, metadata={"unit": unit, "doc": doc, "check": check})


def _true(unit: str, doc: str, check: str = "positive") -> Any:
    return _num(unit, f"true {doc} (none: the controller's value)", check)


@dataclass(frozen=True)
class CraneOverrides:
    """Keys of the file's ``crane:`` the true plant has different (see ``schema.Crane``)."""

    I1: float | None = _true("kg m^2", "slewing drive inertia")
    I2: float | None = _true("kg m^2", "hoist drive inertia")
    I3: float | None = _true("kg m^2", "inertia of the slewing part")
    C1: float | None = _true("N m/rad", "slewing transmission stiffness")
    C2: float | None = _true("N/m", "hoist rope stiffness")
    b1: float | None = _true("N m s/rad", "slewing transmission damping", "nonneg")
    b2: float | None = _true("N s/m", "hoist rope damping", "nonneg")
    b: float | None = _true("N m s/rad", "sway damping", "nonneg")
    m: float | None = _true("kg", "load mass")
    z: float | None = _true("m", "outreach")
    r: float | None = _true("m", "drum radius")
    n: float | None = _true("-", "tackle multiplicity", "positive_int")
    g: float | None = _true("m/s^2", "gravitational acceleration")
    M0: float | None = _true("N m", "slewing resistance torque", "nonneg")


@dataclass(frozen=True)
class MotorOverrides:
    """Keys of a motor of the file's ``motors:`` the true plant has different."""

    M_cr: float | None = _true("N m", "breakdown torque")
    M_n: float | None = _true("N m", "nominal torque")
    i: float | None = _true("-", "gear ratio")
    eta: float | None = _true("-", "gear efficiency", "fraction")
    omega_0: float | None = _true("rad/s", "synchronous speed")
    omega_n: float | None = _true("rad/s", "nominal speed")
    overload: float | None = _true("-", "printed overload ratio")


@dataclass(frozen=True)
class PlantMotors:
    """The true motors' keys (see ``schema.Motors``)."""

    slew: MotorOverrides = field(default_factory=MotorOverrides)
    hoist: MotorOverrides = field(default_factory=MotorOverrides)


@dataclass(frozen=True)
class Gust:
    r"""A 1-cosine gust, the shape of the load standards.

    .. math:: F(t) = \tfrac{F_p}{2}\big(1 - \cos(2\pi (t - t_0)/T_g)\big),
              \quad t_0 \le t \le t_0 + T_g, \text{ else } 0.
    """

    peak: float = _num("N", "peak force F_p on the load (sign: direction)", None, 0.0)
    start: float = _num("s", "start time t_0", "nonneg", 0.0)
    duration: float = _num("s", "duration T_g", default=5.0)


@dataclass(frozen=True)
class Wind:
    """Wind on the load: a constant force plus gusts, per direction at the load.

    Radial: away from the slewing axis; tangential: in the direction of positive slewing.
    """

    radial: float = _num("N", "constant radial force", None, 0.0)
    tangential: float = _num("N", "constant tangential force", None, 0.0)
    settled: bool = field(
        default=False,
        metadata={
            "doc": "the constant wind has blown since long before the run: with initial.state "
            "steady the plant starts on its own steady motion under it (leaning, at the speed "
            "the wind's torque gives the drive); false: it starts with the wind at t = 0"
        },
    )
    gust_radial: Gust | None = field(default=None, metadata={"doc": "radial 1-cosine gust"})
    gust_tangential: Gust | None = field(default=None, metadata={"doc": "tangential 1-cosine gust"})


@dataclass(frozen=True)
class Sensor:
    """One measured signal: white Gaussian noise of standard deviation ``noise``, and a delay."""

    noise: float = _num("(signal)", "standard deviation of the measurement noise", "nonneg", 0.0)
    delay: float = _num("s", "transport delay (rounded to whole samples)", "nonneg", 0.0)


def _sensor(noise: float, doc: str) -> Any:
    return field(default_factory=lambda: Sensor(noise=noise), metadata={"doc": doc})


@dataclass(frozen=True)
class Sensors:
    """What the crane measures (defaults: typical industrial sensors)."""

    slew_motor_speed: Sensor = _sensor(0.05, "slewing motor shaft speed i1 alpha_dot [rad/s]")
    column_angle: Sensor = _sensor(1e-4, "column angle phi [rad] (encoder)")
    drum_angle: Sensor = _sensor(1e-3, "hoist drum angle beta [rad] (encoder)")
    rope_angle_radial: Sensor = _sensor(2e-4, "radial rope angle nu_r at the boom tip [rad]")
    rope_angle_tangential: Sensor = _sensor(
        2e-4, "tangential rope angle nu_t at the boom tip [rad]"
    )
    torque_slew: Sensor = _sensor(500.0, "slewing drive torque M1 from current [N m]")
    torque_hoist: Sensor = _sensor(200.0, "hoist drive torque M2 from current [N m]")


@dataclass(frozen=True)
class Plant:
    """The simulated crane: true parameters, wind, sensors and the noise seed."""

    crane: CraneOverrides = field(default_factory=CraneOverrides)
    motors: PlantMotors = field(default_factory=lambda: PlantMotors())
    wind: Wind = field(default_factory=Wind)
    sensors: Sensors = field(default_factory=Sensors)
    seed: int | float = _num("-", "seed of the measurement noise", "nonneg", 0)


@dataclass(frozen=True)
class Operator:
    """An operator's joystick: speed steps and holds, as ``{time [s]: speed}`` mappings.

    Each entry sets the commanded speed from its time on (a step); ``slew`` is the column
    speed phi_dot [rad/s], ``hoist`` the lowering speed u_dot [m/s] (positive: lowering).
    """

    slew: dict = field(default_factory=lambda: {0.0: 0.0}, metadata={"doc": "{t: rad/s}"})
    hoist: dict = field(default_factory=lambda: {0.0: 0.0}, metadata={"doc": "{t: m/s}"})


@dataclass(frozen=True)
class MpcWeights:
    """Stage cost of the MPC, each term normalised (see :mod:`cranectl.optimal.horizon`)."""

    sway_rate: float = _num("-", "(nu_r'^2 + nu_t'^2) / (0.01 rad/s)^2", "nonneg", 1.0)
    sway: float = _num("-", "(nu - nu_steady)^2 / (0.01 rad)^2", "nonneg", 0.1)
    speed: float = _num("-", "((phi_dot - ref) / 0.01 rad/s)^2", "nonneg", 1.0)
    hoist_speed: float = _num("-", "((u_dot - ref) / 0.01 m/s)^2", "nonneg", 1.0)
    reference: float = _num("-", "((f - f_ref) / 1 Hz)^2 (tracking the optimal)", "nonneg", 0.1)
    elastic: float = _num("-", "((alpha' - phi') / 0.01 rad/s)^2", "nonneg", 0.1)
    smoothness: float = _num("-", "(f' / 1 Hz/s)^2", "nonneg", 0.01)
    soft: float = _num(
        "-", "penalty rho of a softened row's excess (mpc.soft_penalty)", default=1e3
    )


@dataclass(frozen=True)
class Estimator:
    """The extended Kalman filter's process noise (random walks, per sqrt(s))."""

    wind_force: float = _num("N/s^0.5", "random-walk intensity of the wind force", default=300.0)
    column_torque: float = _num(
        "N m/s^0.5", "random-walk intensity of the column disturbance torque", default=3000.0
    )
    acceleration: float = _num(
        "(rate)/s^0.5", "white-noise intensity on every velocity (model error)", "nonneg", 1e-3
    )
    initial_sway: float = _num("rad", "initial standard deviation of the sway angles", default=0.01)
    mass: bool = field(
        default=True,
        metadata={"doc": "estimate the load mass online (a random-walk parameter state)"},
    )
    mass_rate: float = _num(
        "1/s^0.5",
        "random-walk intensity of the load mass, as a fraction of the nominal",
        default=0.02,
    )
    initial_mass: float = _num(
        "-",
        "initial standard deviation of the load mass, as a fraction of the nominal",
        default=0.3,
    )


@dataclass(frozen=True)
class Mpc:
    """The receding-horizon controller (``cranectl mpc``)."""

    track: Literal["optimal", "operator", "hold"] = field(
        default="optimal",
        metadata={"doc": "'optimal': the open-loop optimal start-up; 'operator': the joystick; "
                  "'hold': the initial references (steady slewing)"},
    )  # fmt: skip
    solver: Literal["ipopt", "rti"] = field(
        default="ipopt",
        metadata={"doc": "'ipopt': warm IPOPT re-solves of the full model's collocation OCP; "
                  "'rti': one Gauss-Newton QP per sample on the control model's shooting OCP "
                  "(interval = sample time)"},
    )  # fmt: skip
    t_end: float = _num("s", "closed-loop run time", default=30.0)
    sample_time: float = _num("s", "control sample time", default=0.2)
    horizon: float | None = _num("s", "prediction horizon (none: 1.1 pendulum periods)")
    intervals: int | float = _num(
        "-", "intervals of the horizon (rti: horizon/intervals = sample_time)", "positive_int", 25
    )
    degree: int | float = _num("-", "collocation degree (Radau)", "positive_int", 2)
    soft_penalty: Literal["quadratic", "linear"] = field(
        default="quadratic",
        metadata={"doc": "penalty of the softened path rows' slack: 'quadratic' (rho sigma^2, "
                  "both solvers) or 'linear' (the exact rho sigma; ipopt only)"},
    )  # fmt: skip
    substeps: int | float = _num("-", "plant output steps per sample", "positive_int", 10)
    max_iter: int | float = _num("-", "IPOPT iterations per step", "positive_int", 30)
    compile: bool = field(default=False, metadata={"doc": "compile the NLP's derivatives to C"})
    operator: Operator = field(default_factory=Operator)
    weights: MpcWeights = field(default_factory=MpcWeights)
    estimator: Estimator = field(default_factory=Estimator)
