"""Structural options of the model: choices that change the equations, not just numbers."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal


@dataclass(frozen=True)
class ModelOptions:
    """Structural choices of the model (they change the equations, not just numbers)."""

    sway_damping: Literal["smooth", "paper"] = field(
        default="smooth",
        metadata={
            "doc": "'paper': R = b nu_dot^2/2 (regularised); 'smooth': b (nu_r'^2+nu_t'^2)/2"
        },
    )
    sway_regularisation: float = field(
        default=1e-5,
        metadata={
            "unit": "rad",
            "doc": "eps in nu_eps = sqrt(nu^2 + eps^2) for the paper's damping form",
            "check": "positive",
        },
    )
    resistance: Literal["constant", "smooth_sign"] = field(
        default="constant",
        metadata={"doc": "'constant': -M0 always (paper); 'smooth_sign': -M0 tanh(phi_dot/w)"},
    )
    resistance_speed_scale: float = field(
        default=1e-3,
        metadata={
            "unit": "rad/s",
            "doc": "w in M0 tanh(phi_dot / w) for 'smooth_sign'",
            "check": "positive",
        },
    )
    drive_control: tuple[str, str] = field(
        default=("vf", "vf"),
        metadata={
            "doc": "how the (slewing, hoist) converters drive their motors, 'vf' | 'speed' "
            "(cranectl.model.drives.CONTROLS); a speed loop adds its states to the layout",
            "derived": "motors.<drive>.control",
        },
    )

    def __post_init__(self):
        from .drives import CONTROLS

        if len(self.drive_control) != 2 or not set(self.drive_control) <= set(CONTROLS):
            raise ValueError(f"drive_control is {self.drive_control}; expected two of {CONTROLS}")
