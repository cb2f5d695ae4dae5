"""The gait descriptor: an ordered list of phases and the transitions between them.

Each phase has a name, the set of contact frames pinned to the ground during
it (any number: none in flight, two in double support) and its duration as a
fraction of the step period T, ``a + b·α`` (α the support ratio, a decision
variable where the gait has one).  Between two phases the contacts the next
phase does not pin are released (lift-off: state continuous); the step ends
with the *touchdown* of ``landing`` at (S, 0) (perfectly inelastic impact,
eqs. 48–50), then the leg swap K and the shift by S close the period
(eqs. 10–13).  At touchdown a contact of the last phase stays on the ground
(its velocity zero, its impulse in the impact) when the next step's first
phase pins it (after the swap), and leaves the ground otherwise.

- ``run``:  stance on contacts[0] for αT, flight for (1−α)T, touchdown of contacts[1];
- ``walk``: single support on contacts[0] for the whole step (α = 1), touchdown of
  contacts[1] (which takes over the support: contacts[0] leaves the ground);
- ``walk`` with ``gait.double_support``: double support on both feet for (1−α)T
  (contacts[0] ahead at the origin, contacts[1] behind at (−S, 0): the step begins
  just after heel strike), lift-off of contacts[1], single support on contacts[0]
  for αT, touchdown of contacts[1] at (S, 0) with contacts[0] staying on the ground
  (after the swap it is the next step's rear foot).  α, the single-support share,
  is free within [gait.alpha_min, gait.alpha_max].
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
    count: int = 0                 # whose interval count it takes: 0 solver.intervals_stance, 1 intervals_flight

    @property
    def contact(self) -> str | None:
        """The first pinned frame (None in flight)."""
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
    swap: tuple[tuple[str, str], ...] = ()   # the leg swap K on the contacts (pairs, both ways)

    def starts(self, alpha) -> list:
        """Start of each phase as a fraction of T."""
        out, t = [], 0
        for ph in self.phases:
            out.append(t)
            t = t + ph.fraction(alpha)
        return out

    def swapped(self, contact: str) -> str:
        """The contact that ``contact`` becomes under the leg swap K."""
        pairs = dict(self.swap) or {self.phases[0].contact: self.landing, self.landing: self.phases[0].contact}
        return pairs.get(contact, contact)

    def kept_at_touchdown(self) -> tuple[str, ...]:
        """Contacts of the last phase that stay on the ground through the touchdown: those the
        next step's first phase pins (after the leg swap)."""
        first = set(self.phases[0].contacts)
        return tuple(c for c in self.phases[-1].contacts if c != self.landing and self.swapped(c) in first)

    def released_at_touchdown(self) -> tuple[str, ...]:
        """Contacts of the last phase that leave the ground when ``landing`` touches down."""
        kept = self.kept_at_touchdown()
        return tuple(c for c in self.phases[-1].contacts if c != self.landing and c not in kept)

    def on_ground_at_start(self) -> tuple[str, ...]:
        """Unpinned contacts that are on the ground at the step's first instant: those
        released at touchdown, after the leg swap (the first phase's contact ↔ ``landing``).
        Their height there is the previous support's, zero by the contact, not a choice."""
        return tuple(self.swapped(c) for c in self.released_at_touchdown())

    def free_contacts(self, phase: Phase, contacts) -> list[str]:
        """Contacts not pinned in ``phase`` (each once, in the given order)."""
        return list(dict.fromkeys(c for c in contacts if c not in phase.contacts))

    def released_after(self, i: int) -> tuple[str, ...]:
        """Contacts of phase i that the next phase does not pin (lift-off at its end; none for
        the last phase, whose end is the touchdown)."""
        if i + 1 >= len(self.phases):
            return ()
        return tuple(c for c in self.phases[i].contacts if c not in self.phases[i + 1].contacts)

    def released_before(self, i: int) -> set[str]:
        """Contacts released at some transition before phase i (they lifted off this step)."""
        out: set[str] = set()
        for k in range(i):
            out |= set(self.released_after(k))
        return out

    def swing_from_rest(self) -> bool:
        """Whether the landing foot starts its swing at rest, lifted off a double support (not
        released at the previous touchdown with an upward speed)."""
        return self.landing in self.phases[0].contacts

    def swing_start(self, alpha):
        """When the landing foot leaves the ground, as a fraction of T (the start of the first
        phase that does not pin it; floats or casadi): the swing-height profile runs from there
        to the touchdown."""
        t = 0
        for ph in self.phases:
            if self.landing not in ph.contacts:
                return t
            t = t + ph.fraction(alpha)
        return t


def schedule(kind: str, contacts: tuple[str, str], intervals: tuple[int, int],
             double_support: bool = False) -> Schedule:
    """The phase schedule of gait ``kind`` for feet ``contacts`` (first stance foot first);
    ``double_support``: a walk begins with a double-support phase (``intervals[1]`` intervals)."""
    stance, swing = contacts
    ns, nf = intervals
    swap = ((stance, swing), (swing, stance))
    if kind == "run":
        return Schedule("run", (Phase("stance", (stance,), ns, (0.0, 1.0)),
                                Phase("flight", (), nf, (1.0, -1.0), 1)), swing, None, swap)
    if kind == "walk" and double_support:
        return Schedule("walk", (Phase("double", (stance, swing), nf, (1.0, -1.0), 1),
                                 Phase("stance", (stance,), ns, (0.0, 1.0))), swing, None, swap)
    if kind == "walk":
        return Schedule("walk", (Phase("stance", (stance,), ns, (1.0, 0.0)),), swing, 1.0, swap)
    raise ConfigError("gait.kind", f"unknown gait {kind!r}; allowed: {', '.join(GAITS)}")
