"""Steady-state hydrodynamic flight of a Slocum glider: the truth the virtual glider flies.

Written from the steady-state glider flight model of Merckelbach, Berger, Carpenter,
Smeed and Jansen (2019, J. Atmos. Oceanic Technol. 36, "Quantifying the mixing of a Slocum
glider's flight"; the model of the ``gliderflight`` package), not from the replay's kinematic
sawtooth (:mod:`pipeline.glider.flight`, constant U, constant pitch, no angle of attack).

Forces on a glider gliding steadily along a path at glide angle gamma below (dive) or above
(climb) the horizontal, body pitch theta (magnitude), angle of attack alpha = gamma - theta:

* net buoyancy ``B = g (rho(z) V(z) - m)``, with the hull volume ``V(z) = V0 (1 - eps p(z)) +
  dV`` (hull compressibility eps, the buoyancy pump's ``dV = -/+ pump_m3`` on dive / climb) and
  the mass ``m = rho(0) V0`` (trimmed neutral at the surface with the pump at 0);
* lift ``L = 1/2 rho S a_h alpha U^2`` (perpendicular to the path) and drag ``D = 1/2 rho S
  (Cd0 + Cd1 alpha^2) U^2`` (along it), S the wing reference area.

The balance along and across the path gives ``tan(theta + alpha) = (Cd0 + Cd1 alpha^2) /
(a_h alpha)``, solved for alpha by bisection, and ``|B| = 1/2 rho S U^2 sqrt(CL^2 + CD^2)`` for
the speed along the path U; the glider moves at ``u = U cos(gamma)`` horizontally and ``w = U
sin(gamma)`` vertically. With the defaults (Merckelbach et al.'s Slocum values for Cd0, Cd1,
a_h, S, eps; 110 cc pump) a 26 deg pitch gives alpha = 4.0 deg, u = 0.23 m/s, w = 0.14 m/s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

G_MPS2 = 9.81
#: seawater pressure per metre of depth (Pa/m), rho g at 1025 kg/m^3
PA_PER_M = 1025.0 * G_MPS2


@dataclass(frozen=True)
class HydroParams:
    """Hydrodynamic and buoyancy parameters of a Slocum G2 (SI units)."""

    #: parasitic drag coefficient
    cd0: float = 0.14
    #: induced drag coefficient (per rad^2)
    cd1_per_rad2: float = 2.1
    #: lift-curve slope of hull and wings (per rad)
    ah_per_rad: float = 3.8
    #: wing reference area (m^2)
    area_m2: float = 0.10
    #: hull volume at the surface (m^3)
    volume_m3: float = 0.0595
    #: hull compressibility (1/Pa)
    compressibility_per_pa: float = 6.0e-10
    #: buoyancy pump displacement on either side of neutral (m^3)
    pump_m3: float = 110e-6
    #: surface density (kg/m^3) and its increase with depth (kg/m^4)
    rho_surface_kgpm3: float = 1024.0
    rho_gradient_kgpm4: float = 0.01


def density_kgpm3(depth_m, p: HydroParams) -> np.ndarray:
    """Seawater density at ``depth_m`` (m, positive down): a linear stratification."""
    return p.rho_surface_kgpm3 + p.rho_gradient_kgpm4 * np.asarray(depth_m, float)


def buoyancy_n(depth_m, climbing, p: HydroParams) -> np.ndarray:
    """Net buoyancy (N, positive up) at ``depth_m`` with the pump out (``climbing``) or in."""
    z = np.asarray(depth_m, float)
    dv = np.where(np.asarray(climbing, bool), p.pump_m3, -p.pump_m3)
    vol = p.volume_m3 * (1.0 - p.compressibility_per_pa * PA_PER_M * z) + dv
    return G_MPS2 * (density_kgpm3(z, p) * vol - p.rho_surface_kgpm3 * p.volume_m3)


def angle_of_attack_rad(pitch_rad, p: HydroParams) -> np.ndarray:
    """Steady angle of attack alpha (rad, > 0) at body pitch magnitude ``pitch_rad``: the root of
    ``a_h alpha tan(theta + alpha) - Cd0 - Cd1 alpha^2`` in (0, pi/2 - theta), by bisection."""
    th = np.abs(np.asarray(pitch_rad, float))
    lo, hi = np.full(th.shape, 1e-6), np.maximum(0.5 * np.pi - th - 1e-3, 2e-6)

    def f(a):
        return p.ah_per_rad * a * np.tan(th + a) - p.cd0 - p.cd1_per_rad2 * a * a

    for _ in range(48):
        mid = 0.5 * (lo + hi)
        neg = f(mid) < 0
        lo, hi = np.where(neg, mid, lo), np.where(neg, hi, mid)
    return 0.5 * (lo + hi)


def steady_velocity_mps(pitch_rad, alpha_rad, depth_m, climbing, p: HydroParams) -> tuple[np.ndarray, np.ndarray]:
    """(horizontal u, vertical |w|) through-water speeds (m/s) of the steady glide at pitch
    magnitude ``pitch_rad`` and angle of attack ``alpha_rad`` (rad); 0 where the buoyancy does
    not push the glider the way it is pitched (it stalls)."""
    th, a = np.abs(np.asarray(pitch_rad, float)), np.asarray(alpha_rad, float)
    b = buoyancy_n(depth_m, climbing, p)
    right_way = np.where(np.asarray(climbing, bool), b > 0, b < 0)
    cl, cd = p.ah_per_rad * a, p.cd0 + p.cd1_per_rad2 * a * a
    rho = density_kgpm3(depth_m, p)
    speed = np.sqrt(2.0 * np.abs(b) / (rho * p.area_m2 * np.hypot(cl, cd)))
    speed = np.where(right_way, speed, 0.0)
    gamma = th + a
    return speed * np.cos(gamma), speed * np.sin(gamma)
