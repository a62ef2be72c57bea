"""The closed forms of the linear SVA on the thesis bench (Wiltsie 2010, section 2): steady
state (eqs. 13-16), transfer functions from the input voltage (eqs. 10-12), efficiency
(eq. 17) and the shorted output impedance (eq. 21). They are svasim's own Rust functions.

Parameters default to the thesis: damper B1H, Table 1's motor and gearbox, the bench's
load inertia Jl and damper B2M; any of them is given by keyword, in SI units::

    svasim.sva.steady_state(10.0, b2_nms_per_rad=5.40e-3)
    svasim.sva.impedance(2j * np.pi * np.logspace(-1, 2, 50))
"""

from __future__ import annotations

from typing import Dict, Union

import numpy as np

from . import _svasim

__all__ = [
    "THESIS",
    "steady_state",
    "transfer",
    "impedance",
    "impedance_dc",
    "efficiency",
]

THESIS: Dict[str, float] = dict(_svasim.sva_thesis_parameters())
"""The thesis SVA on its bench: b1_nms_per_rad (B1H), b2_nms_per_rad (B2M), jl_kgm2,
gear_ratio (837/13), torque_constant_nm_per_a, resistance_ohm, rotor_inertia_kgm2,
gearbox_inertia_kgm2."""

ArrayLike = Union[complex, float, np.ndarray, list]


def steady_state(vin_v: float, **params: float) -> Dict[str, float]:
    """ω1, ω2 (rad/s) and τ (N·m) at steady state under ``vin_v`` volts (eqs. 13-16)."""
    w1, w2, tau = _svasim.sva_steady_state(float(vin_v), params)
    return {"omega1_rad_s": w1, "omega2_rad_s": w2, "tau_nm": tau}


def _at(which: str, s: ArrayLike, params: Dict[str, float]) -> np.ndarray:
    s = np.asarray(s, dtype=complex)
    re, im = _svasim.sva_transfer(
        which, s.real.ravel().tolist(), s.imag.ravel().tolist(), params
    )
    return (np.array(re) + 1j * np.array(im)).reshape(s.shape)


def transfer(which: str, s: ArrayLike, **params: float) -> np.ndarray:
    """A transfer function from Vin at the complex frequencies ``s`` (rad/s): ``omega1``
    ((rad/s)/V, eq. 10), ``omega2`` ((rad/s)/V, eq. 11) or ``tau`` (N·m/V, eq. 12)."""
    if which == "impedance":
        raise ValueError("sva: transfer: use impedance() for the output impedance")
    return _at(which, s, params)


def impedance(s: ArrayLike, **params: float) -> np.ndarray:
    """Z_SVA(s) = (s·B1·Jd + B1·Beff)/(s·Jd + B1 + Beff), N·m·s/rad: the output impedance
    with the motor shorted (eq. 21)."""
    return _at("impedance", s, params)


def impedance_dc(**params: float) -> float:
    """Z_SVA(0) = B1·Beff/(B1 + Beff), N·m·s/rad (eq. 21 at s = 0)."""
    return _svasim.sva_impedance_dc(params)


def efficiency(b1_nms_per_rad: float, b2_nms_per_rad: float) -> float:
    """η = B1/(B1 + B2), the power efficiency at steady state (eq. 17)."""
    return _svasim.sva_efficiency(float(b1_nms_per_rad), float(b2_nms_per_rad))
