"""The gait descriptor: an ordered list of phases and the transitions between them.

Each phase has a name, the set of contact frames pinned to the ground during
it and its duration as a fraction of the step period T, ``a + b·α`` (α the
support ratio, a decision variable where the gait has one).  Between two
phases a contact is released (lift-off: state continuous); the step ends with
the *touchdown* of ``landing`` at (S, 0) (perfectly inelastic impact, eqs.
48–50), then the leg swap K and the shift by S close the period (eqs. 10–13).

- ``run``:  stance on contacts[0] for αT, flight for (1−α)T, touchdown of contacts[1];
- ``walk``: single support on contacts[0] for the whole step (α = 1), touchdown of
  contacts[1] (which takes over the support: contacts[0] leaves the ground).
"""
from __future__ import annotations

from dataclasses import dataclass

from ..errors import ConfigError

GAITS = ("run", "walk")


@dataclass(frozen=True)
class Phase:
    name: str
    contacts: tuple[str, ...]      # pinned point frames (empty: flight)
    intervals: int
    share: tuple[float, float]     # duration / T = share[0] + share[1]·α

    @property
    def contact(self) -> str | None:
        """The one pinned frame (None in flight); phases have at most one."""
        return self.contacts[0] if self.contacts else None

    def fraction(self, alpha):
        """Duration as a fraction of T (floats or casadi)."""
        return self.share[0] + self.share[1] * alpha


@dataclass(frozen=True)
class Schedule:
    kind: str
    phases: tuple[Phase, ...]
    landing: str                   # the contact that touches down at the end of the step
    alpha_fixed: float | None      # None: α is a decision variable

    def starts(self, alpha) -> list:
        """Start of each phase as a fraction of T."""
        out, t = [], 0
        for ph in self.phases:
            out.append(t)
            t = t + ph.fraction(alpha)
        return out

    def released_at_touchdown(self) -> tuple[str, ...]:
        """Contacts of the last phase that leave the ground when ``landing`` touches down."""
        return tuple(c for c in self.phases[-1].contacts if c != self.landing)

    def on_ground_at_start(self) -> tuple[str, ...]:
        """Unpinned contacts that are on the ground at the step's first instant: those
        released at touchdown, after the leg swap (the first phase's contact ↔ ``landing``).
        Their height there is the previous support's, zero by the contact, not a choice."""
        swap = {self.phases[0].contact: self.landing, self.landing: self.phases[0].contact}
        return tuple(swap.get(c, c) for c in self.released_at_touchdown())

    def free_contacts(self, phase: Phase, contacts) -> list[str]:
        """Contacts not pinned in ``phase`` (each once, in the given order)."""
        return list(dict.fromkeys(c for c in contacts if c not in phase.contacts))

    def released_before(self, i: int) -> set[str]:
        """Contacts released at some transition before phase i (they lifted off this step)."""
        out: set[str] = set()
        for k in range(1, i + 1):
            out |= set(self.phases[k - 1].contacts) - set(self.phases[k].contacts)
        return out


def schedule(kind: str, contacts: tuple[str, str], intervals: tuple[int, int]) -> Schedule:
    """The phase schedule of gait ``kind`` for feet ``contacts`` (first stance foot first)."""
    stance, swing = contacts
    ns, nf = intervals
    if kind == "run":
        return Schedule("run", (Phase("stance", (stance,), ns, (0.0, 1.0)),
                                Phase("flight", (), nf, (1.0, -1.0))), swing, None)
    if kind == "walk":
        return Schedule("walk", (Phase("stance", (stance,), ns, (1.0, 0.0)),), swing, 1.0)
    raise ConfigError("gait.kind", f"unknown gait {kind!r}; allowed: {', '.join(GAITS)}")
