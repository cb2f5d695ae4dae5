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
- ``hop``: stance on contacts[0] for αT, flight for (1−α)T, touchdown of contacts[0] again at
  (S, 0): no leg swap (K the identity), the other leg carried clear of the ground;
- ``skip``: stance on contacts[0] for αT/2, a hop flight for (1−α)T/2, a second stance on
  contacts[0] for αT/2 (a touchdown *within* the step, where the optimiser puts it), flight for
  (1−α)T/2, touchdown of contacts[1] (each foot steps, then hops);
- ``walk`` with ``gait.double_support``: double support on both feet for (1−α)T
  (contacts[0] ahead at the origin, contacts[1] behind at (−S, 0): the step begins
  just after heel strike), lift-off of contacts[1], single support on contacts[0]
  for αT, touchdown of contacts[1] at (S, 0) with contacts[0] staying on the ground
  (after the swap it is the next step's rear foot).  α, the single-support share,
  is free within [gait.alpha_min, gait.alpha_max].

A touchdown may also fall between two phases of a step (``Schedule.touchdowns_after``): the
contacts the next phase pins and this one leaves free land at the phase boundary, on the ground
at a foothold the optimiser chooses, in a perfectly inelastic impact (eqs. 48–50) that the feet
already on the ground share; the step's landing foot touches down only at its end.

A flat foot may touch the ground with its heel or toe alone (``Phase.pivots``, ``[gait.phases.NAME]
pivot``): a phase's contact *keys* (models/dynamics.py: ``contact_key``) name the foot and its
pivot.  Between two phases a foot on the ground lowers its toe (heel → whole sole: the toe arrives
at rest, no impact) or raises its heel (whole sole → toe); the landing foot touches down on the
pivot the next step's first phase gives the stance foot, and a foot kept through the touchdown
keeps its pivot across the leg swap.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

from ..errors import ConfigError
from ..models.dynamics import PIVOTS, contact_key

GAITS = ("run", "walk", "hop", "skip")


@dataclass(frozen=True)
class Phase:
    name: str
    contacts: tuple[str, ...]      # pinned point frames (empty: flight)
    intervals: int
    share: tuple[float, float]     # duration / T = share[0] + share[1]·α
    count: int = 0                 # whose interval count it takes: 0 solver.intervals_stance, 1 intervals_flight
    pivots: tuple[str, ...] = ()   # per contact: "" the whole sole, "heel" or "toe" (a flat foot rotating about it)

    @property
    def contact(self) -> str | None:
        """The first pinned frame (None in flight)."""
        return self.contacts[0] if self.contacts else None

    def pivot(self, foot: str) -> str:
        """What of ``foot`` touches the ground in this phase: "" (all of it), "heel" or "toe"."""
        return self.pivots[self.contacts.index(foot)] if self.pivots and foot in self.contacts else ""

    @property
    def keys(self) -> tuple[str, ...]:
        """The model's contact key of each pinned contact (models/dynamics.py: contact_key)."""
        return tuple(contact_key(c, self.pivot(c)) for c in self.contacts)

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
    alpha_bounds: tuple[float, float] | None = None   # a free α's bounds
    bound_keys: tuple[str, str] | None = None         # the configuration keys that set them

    @property
    def mirrors(self) -> bool:
        """Whether the period closes with the leg swap K (every gait but a hop: the same foot lands)."""
        return any(a != b for a, b in self.swap)

    def has_swing_profile(self, foot: str) -> bool:
        """Whether ``foot`` is held above the swing-height profile while free: the step's landing foot,
        but in a hop (whose foot swings in its flight alone, above the ground only: docs/gaits.md)."""
        return foot == self.landing and self.mirrors

    def touchdowns_after(self, i: int) -> tuple[str, ...]:
        """Contacts that touch down between phase i and phase i + 1 (pinned in the next phase, free in
        this one): a touchdown within the step, with its impact (none after the last phase, whose end
        is the step's touchdown)."""
        if i + 1 >= len(self.phases):
            return ()
        return tuple(c for c in self.phases[i + 1].contacts if c not in self.phases[i].contacts)

    def lands_at_end(self, i: int, foot: str) -> bool:
        """Whether ``foot`` touches down at phase i's end: the landing foot at the step's end, or a
        foot the next phase pins (a touchdown within the step, a skip's hop)."""
        return (foot == self.landing and i == len(self.phases) - 1) or foot in self.touchdowns_after(i)

    def touchdown_transitions(self) -> tuple[int, ...]:
        """Indices i of the phases after which a touchdown within the step happens."""
        return tuple(i for i in range(len(self.phases) - 1) if self.touchdowns_after(i))

    def starts(self, alpha) -> list:
        """Start of each phase as a fraction of T."""
        out, t = [], 0
        for ph in self.phases:
            out.append(t)
            t = t + ph.fraction(alpha)
        return out

    def swapped(self, contact: str) -> str:
        """The contact that ``contact`` becomes under the leg swap K."""
        return dict(self.swap).get(contact, contact)

    def kept_at_touchdown(self) -> tuple[str, ...]:
        """Contacts of the last phase that stay on the ground through the touchdown: those the
        next step's first phase pins (after the leg swap)."""
        first = set(self.phases[0].contacts)
        return tuple(c for c in self.phases[-1].contacts if c != self.landing and self.swapped(c) in first)

    @property
    def landing_key(self) -> str:
        """The landing foot's contact key: it lands as the next step's first phase pins the
        stance foot (on its heel, its toe or its whole sole)."""
        return contact_key(self.landing, self.phases[0].pivot(self.swapped(self.landing)))

    def touchdown_keys(self) -> tuple[str, ...]:
        """Contact keys of the feet at rest after the touchdown: the landing foot's, then each
        kept contact's (as the last phase pins it)."""
        return (self.landing_key,) + tuple(contact_key(c, self.phases[-1].pivot(c)) for c in self.kept_at_touchdown())

    def pivot_changes(self, i: int) -> tuple[tuple[str, str, str], ...]:
        """(foot, pivot before, pivot after) of each contact whose pivot changes between phase i
        and phase i + 1 (a toe strike "heel" → "", a heel rise "" → "toe")."""
        if i + 1 >= len(self.phases):
            return ()
        a, b = self.phases[i], self.phases[i + 1]
        return tuple((c, a.pivot(c), b.pivot(c)) for c in a.contacts
                     if c in b.contacts and a.pivot(c) != b.pivot(c))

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


# the pivot changes a foot on the ground may make between two phases: its toe lowered onto the ground
# (the foot's rotation about its heel at rest when the toe arrives: no impact), its heel raised
TURNS = (("heel", ""), ("", "toe"))

NAME = re.compile(r"[A-Za-z][A-Za-z0-9]*(_[A-Za-z0-9]+)*")


def builtin_phases(kind: str, contacts: tuple[str, str], gait) -> dict:
    """The built-in gaits as phase tables of the form ``[gait.phases]`` takes (name → PhaseSpec):
    ``run`` (stance free within [alpha_min, alpha_max], flight the rest), ``walk`` (single support
    the whole step) and ``walk`` with ``double_support`` (double support the rest, single support
    free within [alpha_min, alpha_max])."""
    from ..config import PhaseSpec

    stance, swing = contacts
    if kind in ("run", "hop", "skip"):      # (a skip's table is the run's, split in two: see split_skip)
        return {"stance": PhaseSpec([stance], duration_min=gait.alpha_min, duration_max=gait.alpha_max),
                "flight": PhaseSpec([])}
    if kind == "walk" and gait.double_support:
        return {"double": PhaseSpec([stance, swing]),
                "stance": PhaseSpec([stance], duration_min=gait.alpha_min, duration_max=gait.alpha_max)}
    if kind == "walk":
        return {"stance": PhaseSpec([stance])}
    raise ConfigError("gait.kind", f"unknown gait {kind!r}; allowed: {', '.join(GAITS)}")


def schedule_of(gait, contacts: tuple[str, str], intervals: tuple[int, int]) -> Schedule:
    """The schedule of ``gait`` (config.Gait) for feet ``contacts`` (the robot's, first stance
    foot first): its ``phases`` where given (keys named ``gait.phases.NAME...`` in errors), else
    the kind's built-in table (:func:`builtin_phases`; errors name ``gait.alpha_min``/``max``)."""
    if gait.phases:
        return from_phases(gait.kind, gait.phases, contacts, intervals, "gait.phases")
    if gait.kind == "skip":
        return split_skip(from_phases("run", builtin_phases("run", contacts, gait), contacts, intervals, None))
    return from_phases(gait.kind, builtin_phases(gait.kind, contacts, gait), contacts, intervals, None)


def split_skip(run: Schedule) -> Schedule:
    """The built-in skip from the run's schedule: its stance and its flight each split into two
    halves, the first foot landing again in between (stance, hop_flight, hop, flight; each stance
    αT/2, each flight (1−α)T/2, α the total support share within [gait.alpha_min, gait.alpha_max])."""
    import dataclasses

    stance, flight = run.phases

    def half(ph, name):
        return dataclasses.replace(ph, name=name, share=(ph.share[0] / 2, ph.share[1] / 2))
    phases = (half(stance, "stance"), half(flight, "hop_flight"), half(stance, "hop"), half(flight, "flight"))
    return dataclasses.replace(run, kind="skip", phases=phases)


def schedule(kind: str, contacts: tuple[str, str], intervals: tuple[int, int],
             double_support: bool = False) -> Schedule:
    """The built-in schedule of gait ``kind`` (the default α bounds) for feet ``contacts`` (first
    stance foot first); ``double_support``: a walk begins with a double-support phase."""
    from ..config import Gait

    if kind not in GAITS:
        raise ConfigError("gait.kind", f"unknown gait {kind!r}; allowed: {', '.join(GAITS)}")
    return schedule_of(Gait(kind=kind, double_support=double_support), contacts, intervals)


def from_phases(kind: str, specs: dict, contacts: tuple[str, str], intervals: tuple[int, int],
                where: str | None) -> Schedule:
    """The schedule of a phase table (name → config.PhaseSpec, in order), checked: ConfigError
    naming ``where.NAME.KEY`` (``where`` None: a built-in table, whose free bounds are
    gait.alpha_min/alpha_max)."""
    stance, swing = contacts
    # a hop lands the foot it stood on (no leg swap); every other gait lands the other foot
    landing = stance if kind == "hop" else swing
    pair = {stance: stance, swing: swing} if kind == "hop" else {stance: swing, swing: stance}
    ns, nf = intervals
    names = list(specs)

    def key(name, field):
        return f"{where}.{name}.{field}" if where else ("gait.alpha_max" if "max" in field else "gait.alpha_min")

    if not names:
        raise ConfigError(where or "gait.phases", "no phase: give at least one [gait.phases.NAME] table")
    for i, name in enumerate(names):
        sp = specs[name]
        if not NAME.fullmatch(name):
            raise ConfigError(f"{where}.{name}", "a phase name is letters, digits and single underscores, "
                              "beginning with a letter")
        for c in sp.contacts:
            if c not in contacts:
                raise ConfigError(f"{where}.{name}.contacts", f"unknown contact frame {c!r}; the robot's feet: "
                                  f"{', '.join(contacts)}")
        if len(set(sp.contacts)) != len(sp.contacts):
            raise ConfigError(f"{where}.{name}.contacts", f"names a contact twice: {sp.contacts}")
        if i > 0:
            before = specs[names[i - 1]]
            if not sp.contacts and not before.contacts:
                raise ConfigError(f"{where}.{name}.contacts", f"no contact, and neither has phase {names[i - 1]!r} "
                                  "before it: two flights in a row are one flight; merge them")
            new = [c for c in sp.contacts if c not in before.contacts]
            gone = [c for c in before.contacts if c not in sp.contacts]
            if landing in new:
                raise ConfigError(f"{where}.{name}.contacts", f"pins {landing!r}, the step's landing foot, which "
                                  "touches down only at the end of the step (at (S, 0)); pin it in the first "
                                  "phases only, or land the other foot within the step")
            if new and gone:
                raise ConfigError(f"{where}.{name}.contacts", f"pins {new[0]!r} as {gone[0]!r} leaves the "
                                  f"ground after phase {names[i - 1]!r}: a touchdown and a lift-off at the same "
                                  "instant; give them a phase between")
        for foot, piv in sp.pivot.items():
            if foot not in sp.contacts:
                raise ConfigError(f"{where}.{name}.pivot", f"names {foot!r}, which the phase does not pin "
                                  f"(its contacts: {', '.join(sp.contacts) or 'none'})")
            if piv not in PIVOTS:
                raise ConfigError(f"{where}.{name}.pivot.{foot}", f"got {piv!r}; a foot pivots on its "
                                  f"{' or its '.join(PIVOTS)} (unset: the whole sole touches)")
        if i > 0:
            before = specs[names[i - 1]]
            for foot in (c for c in sp.contacts if c in before.contacts):
                was, now = before.pivot.get(foot, ""), sp.pivot.get(foot, "")
                if was != now and new:
                    raise ConfigError(f"{where}.{name}.pivot", f"{foot!r} goes from {was or 'the whole sole'} "
                                      f"to {now or 'the whole sole'} as {new[0]!r} touches down: a foot on the "
                                      "ground keeps its pivot through a touchdown")
                if was != now and (was, now) not in TURNS:
                    raise ConfigError(f"{where}.{name}.pivot", f"{foot!r} goes from {was or 'the whole sole'} "
                                      f"to {now or 'the whole sole'}: a foot on the ground lowers its toe "
                                      "(heel → whole sole) or raises its heel (whole sole → toe); a part "
                                      "that left the ground touches down only at the end of the step")
        if sp.intervals is not None and not 1 <= sp.intervals <= 2000:
            raise ConfigError(f"{where}.{name}.intervals", f"got {sp.intervals}; must be between 1 and 2000")
        for field in ("duration", "duration_min", "duration_max"):
            v = getattr(sp, field)
            if v is not None and not 0 < v < 1:
                raise ConfigError(f"{where}.{name}.{field}", f"got {v}; a share of the step period lies in (0, 1)")
        if sp.duration is not None and (sp.duration_min is not None or sp.duration_max is not None):
            raise ConfigError(f"{where}.{name}.duration", "give a fixed duration or duration_min/duration_max "
                              "bounds, not both")
    if stance not in specs[names[0]].contacts:
        raise ConfigError(f"{where}.{names[0]}.contacts" if where else "gait.kind",
                          f"the first phase must pin the robot's first foot {stance!r} (the foot the last "
                          "touchdown landed on)")
    if landing in specs[names[-1]].contacts:
        raise ConfigError(f"{where}.{names[-1]}.contacts" if where else "gait.kind",
                          f"the last phase must leave {landing!r} free: it touches down at (S, 0) to end the step")
    last_down = set(specs[names[-1]].contacts) | {landing}
    for c in specs[names[0]].contacts:
        other = pair.get(c, c)
        if other not in last_down:
            raise ConfigError(f"{where}.{names[0]}.contacts", f"pins {c!r} at the step's start, but after the leg "
                              f"swap it is {other!r}, which is not on the ground at the touchdown ending the step")
    first, final = specs[names[0]], specs[names[-1]]
    for c in final.contacts:
        other = pair.get(c, c)
        if other in first.contacts and final.pivot.get(c, "") != first.pivot.get(other, ""):
            raise ConfigError(f"{where}.{names[0]}.pivot", f"{other!r} pivots on "
                              f"{first.pivot.get(other) or 'its whole sole'} at the step's start, but before "
                              f"the leg swap it is {c!r}, on {final.pivot.get(c) or 'its whole sole'} at the "
                              "touchdown: the two must match")
    # durations: fixed, free (one timing variable α) or the rest of T
    fixed = {n: specs[n].duration for n in names if specs[n].duration is not None}
    free = [n for n in names if specs[n].duration_min is not None or specs[n].duration_max is not None]
    rest = [n for n in names if n not in fixed and n not in free]
    F = float(sum(fixed.values()))
    if len(free) > 1 or len(rest) > 1:
        extra = (free if len(free) > 1 else rest)[1]
        raise ConfigError(f"{where}.{extra}.duration", "one timing variable: at most one phase with "
                          "duration_min/duration_max and one without any duration (the rest of T); give this "
                          "one a fixed duration")
    shares: dict[str, tuple[float, float]] = {n: (d, 0.0) for n, d in fixed.items()}
    alpha_fixed, bounds = None, None
    if not free and not rest:
        if abs(F - 1) > 1e-9:
            raise ConfigError(f"{where}.{names[-1]}.duration", f"the phases' durations sum to {F:g} of the step "
                              "period, not 1; let one phase take the rest (no duration)")
        alpha_fixed = 1.0
    elif not free:
        if F >= 1 - 1e-9:
            raise ConfigError(f"{where}.{rest[0]}.duration", f"the fixed durations take {F:g} of the step period, "
                              f"leaving none for phase {rest[0]!r}")
        shares[rest[0]] = (1 - F, 0.0)
        alpha_fixed = 1.0
    else:
        sp = specs[free[0]]
        lo = sp.duration_min if sp.duration_min is not None else 0.0
        hi = sp.duration_max if sp.duration_max is not None else 1.0
        if lo > hi:
            raise ConfigError(key(free[0], "duration_min"), f"{lo:g} exceeds the largest share {hi:g}")
        room = 1 - F
        if rest:
            if lo >= room - 1e-9:
                raise ConfigError(key(free[0], "duration_min"), f"{lo:g} leaves no time for phase {rest[0]!r} "
                                  f"(the fixed durations take {F:g} of the step period)")
            shares[free[0]], shares[rest[0]] = (0.0, 1.0), (room, -1.0)
            bounds = (lo, min(hi, room))
        else:
            if not lo - 1e-9 <= room <= hi + 1e-9:
                raise ConfigError(key(free[0], "duration_min" if room < lo else "duration_max"),
                                  f"the durations cannot sum to the step period: the fixed ones leave {room:g} "
                                  f"of it for phase {free[0]!r}, outside [{lo:g}, {hi:g}]")
            shares[free[0]] = (room, 0.0)
            alpha_fixed = 1.0
    flight = any(not specs[n].contacts for n in names)
    within = any(c not in specs[a].contacts for a, b in zip(names, names[1:]) for c in specs[b].contacts)
    label = "walk" if not flight else "skip" if within else "run"
    if where and kind != label and not (kind == "hop" and flight):
        # gait.kind labels a sequence of one's own (solution.json's gait, the replay, compare-gaits); a
        # hop also decides which foot lands (the first: no leg swap)
        what = ("a touchdown within the step" if within else "a flight, no touchdown within the step" if flight
                else "no flight")
        raise ConfigError("gait.kind", f"{kind!r} does not label these phases ({what}): set gait.kind = "
                          f"\"{label}\"" + (" (or \"hop\", landing the first foot again)" if flight else ""))
    # unset intervals: solver.intervals_stance with one contact, intervals_flight with none or several
    # (a flight, a double support: the short phases)
    # (a hop's flight is as long as its stance: intervals_stance)
    count = {n: 0 if len(specs[n].contacts) == 1 or (kind == "hop" and not specs[n].contacts) else 1 for n in names}
    phases = tuple(Phase(n, tuple(specs[n].contacts), specs[n].intervals or (ns, nf)[count[n]], shares[n],
                         count[n], tuple(specs[n].pivot.get(c, "") for c in specs[n].contacts)
                         if specs[n].pivot else ()) for n in names)
    keys = (key(free[0], "duration_min"), key(free[0], "duration_max")) if bounds else None
    return Schedule(kind, phases, landing, alpha_fixed, tuple(pair.items()), bounds, keys)
