"""Who rests on whom: the contact stack of a set of contacts."""

from __future__ import annotations

from dataclasses import dataclass

from .types import Contact

#: |normal_z| above this makes a contact a support (one body on the other)
VERTICAL = 0.5
#: tangential speed (m/s) above which a pair slips
SLIP_SPEED = 1e-4


@dataclass(frozen=True)
class Support:
    """``upper`` rests on ``lower``, pressing with ``load`` (N); ``utilisation``
    ``|F_t| / (μs N)`` where known."""

    upper: str
    lower: str
    load: float
    slipping: bool
    utilisation: float | None = None


@dataclass(frozen=True)
class ContactStack:
    """The supports (vertical contacts) and side contacts of one instant.

    Per-body totals are physical; how a statically indeterminate stack splits a
    load between two supports depends on the engine's solver.
    """

    supports: tuple[Support, ...]
    side: tuple[Contact, ...]

    def supporters_of(self, body: str) -> list[str]:
        """Names of the bodies ``body`` rests on."""
        return [s.lower for s in self.supports if s.upper == body]

    def load_on(self, body: str) -> float:
        """Total normal load (N) that ``body`` carries from the bodies resting on it."""
        return sum(s.load for s in self.supports if s.lower == body)

    def text(self) -> str:
        """A tree from the ground up: each body under what it rests on."""
        children: dict[str, list[Support]] = {}
        for s in self.supports:
            children.setdefault(s.lower, []).append(s)
        uppers = {s.upper for s in self.supports}
        roots = sorted(lower for lower in children if lower not in uppers)
        lines: list[str] = []

        def walk(name: str, prefix: str, seen: frozenset) -> None:
            kids = sorted(children.get(name, []), key=lambda s: s.upper)
            for k, s in enumerate(kids):
                last = k == len(kids) - 1
                use = "" if s.utilisation is None else f", friction {s.utilisation:.2f} of μs N"
                flag = ", slipping" if s.slipping else ""
                lines.append(f"{prefix}{'└── ' if last else '├── '}{s.upper} "
                             f"({s.load:.1f} N{use}{flag})")
                if s.upper not in seen:
                    walk(s.upper, prefix + ("    " if last else "│   "), seen | {s.upper})

        for root in roots:
            lines.append(root)
            walk(root, "", frozenset({root}))
        for c in self.side:
            lines.append(f"side: {c.body_a} | {c.body_b} ({c.normal_force:.1f} N)")
        return "\n".join(lines)


def contact_stack(contacts: list[Contact], slip_threshold: float = SLIP_SPEED,
                  utilisation=None) -> ContactStack:
    """Sort contacts into supports (A on B where normal_z > 0.5, B on A where
    < −0.5; the normal points from B to A) and side contacts. ``utilisation``
    (one value per contact, ``|F_t| / (μs N)``) is carried into the supports."""
    supports, side = [], []
    uses = [None] * len(contacts) if utilisation is None else list(utilisation)
    for c, use in zip(contacts, uses):
        slipping = c.slip_speed > slip_threshold
        if c.normal[2] > VERTICAL:
            supports.append(Support(c.body_a, c.body_b, c.normal_force, slipping, use))
        elif c.normal[2] < -VERTICAL:
            supports.append(Support(c.body_b, c.body_a, c.normal_force, slipping, use))
        else:
            side.append(c)
    return ContactStack(tuple(supports), tuple(side))
