"""Energy costs, written once for both casadi graphs and numpy arrays.

Each cost is an integrand over one step, split into a *smooth* part and
*positive parts* ``max(p, 0)``.  Transcriptions minimise a positive part with a
slack ``s ≥ p, s ≥ 0`` (exact at the optimum, no kink for the NLP); numpy
evaluation takes the max directly.  Every value is reported as mean power over
the step (W), torque-squared as mean Σ τ² ((N m)²).

- ``net-work``      eq. (9): Σ θ̇ᵢ nᵢ, ideal actuators with regeneration (the paper's)
- ``positive-work`` Σ max(θ̇ᵢ nᵢ, 0): no regeneration
- ``electrical``    Σ (θ̇ᵢ nᵢ + nᵢ² R/(k_t G)²), per joint max(·, 0) without regeneration
- ``torque-squared`` Σ nᵢ²
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

UNITS = {"net-work": "W", "positive-work": "W", "electrical": "W", "torque-squared": "N^2 m^2"}


@dataclass(frozen=True)
class CostTerms:
    """Integrand = smooth + Σ max(positive_parts, 0) (+ Σ θ̇ᵢnᵢ if ``net_power``).

    ``net_power`` marks the net actuator power Σ θ̇ᵢnᵢ, kept apart because its
    integral over a periodic step equals the landing-impact loss (work–energy
    theorem); transcriptions may use either form."""

    smooth: object
    positive_parts: list
    net_power: bool = False


@dataclass(frozen=True)
class EnergyCost:
    name: str
    joule: tuple[float, ...]          # R/(k_t G)² per joint, W/(N m)²
    regeneration: bool = False

    def terms(self, tau, omega) -> CostTerms:
        """Integrand pieces for joint torques ``tau`` and speeds ``omega``
        (sequences of scalars: casadi or float)."""
        n = len(self.joint_range(tau))
        power = [omega[i] * tau[i] for i in range(n)]
        if self.name == "net-work":
            return CostTerms(0, [], net_power=True)
        if self.name == "positive-work":
            return CostTerms(0, power)
        if self.name == "electrical":
            if self.regeneration:
                return CostTerms(sum(self.joule[i] * tau[i] ** 2 for i in range(n)), [], net_power=True)
            return CostTerms(0, [power[i] + self.joule[i] * tau[i] ** 2 for i in range(n)])
        if self.name == "torque-squared":
            return CostTerms(sum(tau[i] ** 2 for i in range(n)), [])
        raise ValueError(f"unknown cost {self.name!r}")

    @staticmethod
    def joint_range(tau):
        return range(tau.shape[0]) if hasattr(tau, "shape") else range(len(tau))

    def integrand(self, tau: np.ndarray, omega: np.ndarray) -> np.ndarray:
        """numpy integrand; tau, omega of shape (n_joints, n_samples)."""
        t = self.terms(list(tau), list(omega))
        val = np.asarray(t.smooth, float) + sum(np.maximum(p, 0.0) for p in t.positive_parts)
        if t.net_power:
            val = val + np.sum(tau * omega, axis=0)
        return np.broadcast_to(val, tau.shape[1:]).astype(float)


def all_costs(joule: tuple[float, ...], regeneration: bool) -> dict[str, EnergyCost]:
    """One instance of every registered cost (the electrical one with the
    configured regeneration flag)."""
    return {
        "net-work": EnergyCost("net-work", joule),
        "positive-work": EnergyCost("positive-work", joule),
        "electrical": EnergyCost("electrical", joule, regeneration),
        "torque-squared": EnergyCost("torque-squared", joule),
    }
