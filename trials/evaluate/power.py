"""A stated power model of a micro quadrotor: flight endurance and perimeter per charge.

The rotor model is the rotary-wing power curve of Zeng, Xu and Zhang (2019), eq. (12), built
from momentum theory (induced power, with its forward-flight correction), blade-element profile
drag (with the advance-ratio term ``3 V^2 / U_tip^2``) and parasitic drag of the airframe::

    P_rotor(V) = P0 (1 + 3 V^2 / U_tip^2)
               + Pi (sqrt(1 + V^4 / (4 v0^4)) - V^2 / (2 v0^2))^(1/2)
               + 1/2 rho S_fp V^3
    P0 = delta / 8 * rho * s * A * U_tip^3          (blade profile power in hover)
    Pi = (1 + k) W^(3/2) / sqrt(2 rho A)            (induced power in hover)
    v0 = sqrt(W / (2 rho A))                        (mean induced velocity in hover)

``A`` is the disc area of all rotors together. The rotor power is shaft power; the battery
supplies it through motors and ESCs of efficiency ``eta_motor``, plus the avionics and the
compute (the measured CPU time per agent, scaled to the embedded SoC, at ``w_per_core``)::

    P_elec(V) = P_rotor(V) / eta_motor + P_avionics + P_compute
    endurance(V) = usable_fraction * battery_Wh / P_elec(V)
    perimeter per charge(V) = V * endurance(V)

Every parameter has its source in :data:`PARAMETERS` (the report prints the table). Pure
functions, stdlib only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["PARAMETERS", "Airframe", "Param", "electrical_power_w", "endurance", "rotor_power_w"]

G_MPS2 = 9.80665


@dataclass(frozen=True)
class Param:
    name: str
    value: float
    unit: str
    source: str


_ZENG = "Zeng, Xu, Zhang, IEEE Trans. Wireless Commun. 18(4), 2019, Table I"
_DJI = "DJI Mavic 3 Thermal (M3T) specifications, enterprise.dji.com/mavic-3-enterprise/specs"

#: The model's parameters, their units and where each comes from.
PARAMETERS: tuple[Param, ...] = (
    Param("mass_kg", 0.920, "kg", f"{_DJI}: take-off weight"),
    Param("battery_Wh", 77.0, "Wh", f"{_DJI}: 5000 mAh at 15.4 V"),
    Param("usable_fraction", 0.85, "-", "assumed: land with a 15 % reserve (common practice)"),
    Param("rotors", 4.0, "-", "quadrotor"),
    Param("rotor_radius_m", 0.119, "m", f"{_DJI}: 9453F propellers (9.4 in diameter)"),
    Param("tip_speed_mps", 75.0, "m/s", "assumed: about 6000 rpm in hover for a 9.4 in propeller"),
    Param("solidity", 0.1, "-", "assumed: two-blade small propeller (Zeng et al. use 0.05)"),
    Param("profile_drag_coeff", 0.012, "-", _ZENG),
    Param("induced_correction_k", 0.1, "-", _ZENG),
    Param("flat_plate_area_m2", 0.012, "m2", "assumed: frontal area 0.012 m2, drag coefficient 1"),
    Param("air_density_kgpm3", 1.225, "kg/m3", "ISA sea level"),
    Param(
        "eta_motor", 0.75, "-", "assumed: brushless motor and ESC efficiency of small UAVs, 0.7-0.8"
    ),
    Param(
        "avionics_W",
        6.0,
        "W",
        "assumed: flight controller, GNSS and radio about 4 W plus a Boson 640 (under 1 W, "
        "Teledyne FLIR datasheet) and an RGB camera",
    ),
    Param(
        "w_per_core",
        2.0,
        "W",
        "assumed: one Cortex-A76 core near 2.4 GHz draws about 1.5-2 W under load (AnandTech "
        "measurements of Snapdragon 855 and Kirin 980 prime cores)",
    ),
    Param("max_hover_min_spec", 40.0, "min", f"{_DJI}: max hovering time (model check)"),
    Param("max_speed_mps_spec", 21.0, "m/s", f"{_DJI}: max horizontal speed (model check)"),
)


def _p(name: str) -> float:
    return next(p.value for p in PARAMETERS if p.name == name)


@dataclass(frozen=True)
class Airframe:
    """The quadrotor of :data:`PARAMETERS` (override a field to explore another airframe)."""

    mass_kg: float = _p("mass_kg")
    battery_Wh: float = _p("battery_Wh")
    usable_fraction: float = _p("usable_fraction")
    rotors: float = _p("rotors")
    rotor_radius_m: float = _p("rotor_radius_m")
    tip_speed_mps: float = _p("tip_speed_mps")
    solidity: float = _p("solidity")
    profile_drag_coeff: float = _p("profile_drag_coeff")
    induced_correction_k: float = _p("induced_correction_k")
    flat_plate_area_m2: float = _p("flat_plate_area_m2")
    air_density_kgpm3: float = _p("air_density_kgpm3")
    eta_motor: float = _p("eta_motor")
    avionics_W: float = _p("avionics_W")
    w_per_core: float = _p("w_per_core")

    @property
    def disc_area_m2(self) -> float:
        return self.rotors * math.pi * self.rotor_radius_m**2

    @property
    def weight_n(self) -> float:
        return self.mass_kg * G_MPS2


def rotor_power_w(af: Airframe, v_mps: float) -> dict[str, float]:
    """Shaft power at level forward speed ``v_mps``: profile, induced, parasitic and total."""
    rho, a, w = af.air_density_kgpm3, af.disc_area_m2, af.weight_n
    p0 = af.profile_drag_coeff / 8.0 * rho * af.solidity * a * af.tip_speed_mps**3
    pi = (1.0 + af.induced_correction_k) * w**1.5 / math.sqrt(2.0 * rho * a)
    v0 = math.sqrt(w / (2.0 * rho * a))
    v = float(v_mps)
    profile = p0 * (1.0 + 3.0 * v * v / af.tip_speed_mps**2)
    induced = pi * math.sqrt(math.sqrt(1.0 + v**4 / (4.0 * v0**4)) - v * v / (2.0 * v0 * v0))
    parasitic = 0.5 * rho * af.flat_plate_area_m2 * v**3
    return {
        "profile_W": profile,
        "induced_W": induced,
        "parasitic_W": parasitic,
        "rotor_W": profile + induced + parasitic,
    }


def electrical_power_w(af: Airframe, v_mps: float, compute_cores: float) -> dict[str, float]:
    """Battery power at ``v_mps`` with ``compute_cores`` embedded cores busy (a fraction)."""
    rotor = rotor_power_w(af, v_mps)
    compute = max(0.0, float(compute_cores)) * af.w_per_core
    total = rotor["rotor_W"] / af.eta_motor + af.avionics_W + compute
    return {**rotor, "compute_W": compute, "avionics_W": af.avionics_W, "total_W": total}


def endurance(af: Airframe, v_mps: float, compute_cores: float) -> dict[str, float]:
    """Power, flight endurance (min) and the ground covered per charge (km) at ``v_mps``."""
    p = electrical_power_w(af, v_mps, compute_cores)
    hours = af.usable_fraction * af.battery_Wh / p["total_W"]
    return {**p, "endurance_min": 60.0 * hours, "range_km": v_mps * 3.6 * hours}
