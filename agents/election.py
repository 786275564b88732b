"""Leadership: who leads, in which term, and how a weak or silent leader is replaced.

Rules (sans-I/O; time is an argument):

* A *term* is a leadership epoch (uint16 on the wire). Every valid Guidance names its term.
  Guidance of a lower term than ours is stale and ignored. A higher term always wins: we adopt
  its sender as leader at once, stepping down if we were leading or claiming.
* Two claimants of the same term are resolved like reselection: highest score, then lowest
  id (``clash_winner``). A claimant's score is its health *as seen on the wire* (the ``health``
  of its latest State beacon; our own is the health we last beaconed, i.e. passed to
  ``tick``), rounded down to a class of ``clash_score_step`` so that the small drift between
  two observers' samples of the same peer rarely changes the verdict. An unknown score, or
  a contest heard for longer than ``clash_s`` (the two sides disagree), falls back to lowest
  id, which every observer evaluates identically. A claimant whose latest beacon shows that
  it stepped down in this term (FOLLOWER of someone else) loses; two claimants that each
  stepped down for the other are resolved by the lower id claiming the term again. Hence the
  team converges on one leader even when loss lets two agents claim simultaneously.
* A follower holds a *lease* on its leader: nothing heard from it (guidance or LEADER beacon)
  for ``lease_s`` (about three guidance periods) or a liveliness loss means the leader is lost.
  A lapsed lease is only a suspicion while a peer that still hears the leader vouches for it
  (a fresh NOMINAL/DEGRADED beacon following the same leader and term): one follower's loss
  burst must not depose a healthy leader. Suspects beacon HANDOVER, so they never vouch for
  each other, and a dead leader is confirmed about ``vouch_s`` after the last lease lapses.
* A leader whose health is below ``weak_health`` resigns on purpose when a healthier peer is
  alive: it stops leading and advertises HANDOVER, which followers treat like a lost leader.
* Reselection ranks the alive candidates (heard within ``alive_s``, health at least
  ``weak_health`` unless none is) by highest health *class* (``clash_score_step``), then
  lowest id. Healths within a class differ by drift (a battery a little lower), not by
  fitness to lead, and among followers the lowest id holds the slot nearest the leader
  (slots go by id), so the formation moves least. The best claims at once with term + 1;
  the k-th waits ``k * claim_backoff_s`` so that, if the better ones are dead too, someone
  still claims.
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = [
    "ElectionConfig",
    "Leadership",
    "PeerView",
    "clash_winner",
    "rank_candidates",
    "score_class",
]

NO_LEADER = 255
ROLE_FOLLOWER, ROLE_LEADER, ROLE_CANDIDATE = 0, 1, 2
MODE_NOMINAL, MODE_DEGRADED, MODE_HANDOVER = 0, 1, 2
TERM_MOD = 1 << 16


@dataclass(frozen=True)
class ElectionConfig:
    """Timing and thresholds of leadership (seconds, health 0..1)."""

    lease_s: float = 1.5
    alive_s: float = 1.5
    claim_backoff_s: float = 0.6
    weak_health: float = 0.35
    #: a resigning leader waits this long in HANDOVER before leading again is possible
    resign_hold_s: float = 5.0
    #: a leader resigns only after its health stayed below ``weak_health`` this long
    weak_hold_s: float = 2.0
    #: a peer's beacon vouches for the leader (it still hears it) for this long
    vouch_s: float = 0.45
    #: ... but no vouching keeps a silent leader for longer than this
    max_silence_s: float = 4.5
    #: same-term clash: health is compared in classes of this width (0..1)
    clash_score_step: float = 0.1
    #: same-term clash heard for longer than this: lowest id decides alone
    clash_s: float = 2.0


@dataclass
class PeerView:
    """The last beacon heard from one peer."""

    last_heard_s: float
    health: float
    role: int
    term: int
    leader: int
    mode: int


def term_newer(a: int, b: int) -> bool:
    """True when term ``a`` is after ``b`` (16-bit serial arithmetic)."""
    d = (a - b) % TERM_MOD
    return 0 < d < TERM_MOD // 2


def score_class(health: float | None, step: float) -> int | None:
    """The wire health (1/255 resolution) as a class of width ``step``; None if unknown."""
    if health is None:
        return None
    wire = round(min(1.0, max(0.0, float(health))) * 255.0)
    return int(wire // max(step * 255.0, 1.0))


def clash_winner(
    a: int, b: int, score_a: int | None, score_b: int | None, *, id_only: bool = False
) -> int:
    """Winner of a same-term clash between claimants ``a`` and ``b``.

    Highest score class, then lowest id; an unknown score (None) or ``id_only`` leaves the
    lowest id alone to decide, so every observer reaches the same verdict from the same ids.
    """
    if not id_only and score_a is not None and score_b is not None and score_a != score_b:
        return a if score_a > score_b else b
    return min(a, b)


def rank_candidates(
    candidates: dict[int, float],
    weak_health: float,
    exclude: frozenset[int] = frozenset(),
    step: float = 0.0,
) -> list[int]:
    """Order candidate ids by highest health (its class of width ``step`` when ``step`` > 0)
    then lowest id; weak ones only when nobody else is strong."""
    ids = [i for i in candidates if i not in exclude]
    strong = [i for i in ids if candidates[i] >= weak_health]
    pool = strong if strong else ids
    if step > 0:
        return sorted(pool, key=lambda i: (-score_class(candidates[i], step), i))
    return sorted(pool, key=lambda i: (-candidates[i], i))


@dataclass
class Leadership:
    """One agent's view of leadership.

    Parameters
    ----------
    my_id : int
    start_leader : int
        The id that leads at term 0 (agent 0 by default).
    now_s : float
        Mission time at creation: the first lease runs from here.
    """

    my_id: int
    start_leader: int = 0
    now_s: float = 0.0
    config: ElectionConfig = field(default_factory=ElectionConfig)

    def __post_init__(self) -> None:
        self.term = 0
        self.leader = self.start_leader
        self.role = ROLE_LEADER if self.my_id == self.start_leader else ROLE_FOLLOWER
        self.last_guidance_s = self.now_s
        self.lost_since_s: float | None = None
        self.lost_leader: int | None = None
        self.lost_term: int = 0
        self.resigned_at_s: float | None = None
        self._weak_since_s: float | None = None
        self.lost_reason = ""
        self._confirmed_s: float | None = None
        self.peers: dict[int, PeerView] = {}
        self.my_health: float | None = None  # as last passed to tick (and beaconed)
        self._clash_term: int | None = None
        self._clash_since_s = 0.0
        self.changes: list[tuple[str, int, int, int]] = []  # (reason, old_role, term, leader)

    # ---- queries --------------------------------------------------------------------------

    @property
    def is_leader(self) -> bool:
        return self.role == ROLE_LEADER

    @property
    def in_handover(self) -> bool:
        return self.lost_since_s is not None or self.resigned_at_s is not None

    def has_valid_leader(self, now_s: float) -> bool:
        if self.is_leader:
            return True
        return (
            self.lost_since_s is None
            and self.leader != NO_LEADER
            and now_s - self.last_guidance_s <= self.config.lease_s
        )

    def alive_peers(self, now_s: float) -> dict[int, PeerView]:
        return {
            i: p for i, p in self.peers.items() if now_s - p.last_heard_s <= self.config.alive_s
        }

    # ---- inputs ---------------------------------------------------------------------------

    def on_state(self, sender: int, msg, now_s: float) -> None:
        """A peer's State beacon: liveness, health, and its claim if it leads."""
        self.peers[sender] = PeerView(
            now_s, float(msg.health), int(msg.role), int(msg.term), int(msg.leader), int(msg.mode)
        )
        if int(msg.role) == ROLE_LEADER:
            self._consider_claim(sender, int(msg.term), now_s)
        if (
            sender == self.leader
            and not self.is_leader
            and self.lost_since_s is None
            and int(msg.role) != ROLE_LEADER
            and int(msg.mode) == MODE_HANDOVER
            and int(msg.term) == self.term
        ):
            # Our leader resigned on purpose: reselect now rather than wait for the lease.
            self._leader_lost(now_s, "leader_resigned")
        elif (
            sender == self.leader
            and not self.is_leader
            and self.lost_since_s is None
            and int(msg.role) == ROLE_FOLLOWER
            and int(msg.term) == self.term
            and int(msg.leader) == self.my_id
            and self.my_id < sender
        ):
            # Each of two claimants stepped down for the other: the lower id takes the term.
            self._set(ROLE_LEADER, self.term, self.my_id, "claimed")

    def on_guidance(self, sender: int, msg, now_s: float) -> bool:
        """A Guidance message; True when it is from the leader we now follow."""
        term = int(msg.term)
        if term != self.term and not term_newer(term, self.term):
            return False  # stale term
        return self._consider_claim(sender, term, now_s)

    def on_peer_lost(self, peer: int, now_s: float) -> None:
        self.peers.pop(peer, None)
        if peer == self.leader and not self.is_leader and self.lost_since_s is None:
            self._leader_lost(now_s, "leader_liveliness_lost")

    # ---- periodic -------------------------------------------------------------------------

    def tick(self, now_s: float, my_health: float) -> None:
        """Lease expiry, deliberate resignation, and claiming after a loss."""
        cfg = self.config
        self.my_health = float(my_health)
        if self.is_leader:
            alive = self.alive_peers(now_s)
            better = [
                i for i, p in alive.items() if p.health > my_health and p.health >= cfg.weak_health
            ]
            if my_health >= cfg.weak_health:
                self._weak_since_s = None
            elif self._weak_since_s is None:
                self._weak_since_s = now_s
            weak_long = (
                self._weak_since_s is not None and now_s - self._weak_since_s >= cfg.weak_hold_s
            )
            if weak_long and better:
                self._weak_since_s = None
                self._set(ROLE_FOLLOWER, self.term, self.my_id, "resigned_low_health")
                self.resigned_at_s = now_s
                self._leader_lost(now_s, "resigned_low_health")
            return
        if self.resigned_at_s is not None and now_s - self.resigned_at_s > cfg.resign_hold_s:
            self.resigned_at_s = None
        if self.lost_since_s is None:
            if now_s - self.last_guidance_s > cfg.lease_s:
                self._leader_lost(now_s, "lease_expired")
            else:
                return
        # Leader silent: while a peer that still hears it vouches for it, this is our own
        # loss burst, not a dead leader; keep following the propagated estimate.
        if (
            self.lost_reason == "lease_expired"
            and now_s - self.last_guidance_s <= cfg.max_silence_s
            and self._vouched(now_s)
        ):
            self._confirmed_s = None
            return
        if self._confirmed_s is None:
            self._confirmed_s = now_s
        # Leader lost: rank and maybe claim.
        candidates = {i: p.health for i, p in self.alive_peers(now_s).items()}
        candidates[self.my_id] = my_health
        exclude = {self.lost_leader} if self.lost_leader is not None else set()
        if self.resigned_at_s is not None:
            exclude.add(self.my_id)
        ranking = rank_candidates(
            candidates, cfg.weak_health, frozenset(exclude), cfg.clash_score_step
        )
        if self.my_id not in ranking:
            return
        rank = ranking.index(self.my_id)
        if now_s - self._confirmed_s >= rank * cfg.claim_backoff_s:
            self.lost_since_s = None
            self.lost_leader = None
            self._set(ROLE_LEADER, (self.term + 1) % TERM_MOD, self.my_id, "claimed")

    def force_claim(self, term: int) -> None:
        """Claim ``term`` at once (fault injection: a partitioned agent that believes the
        leader is gone). The ordinary term rules then resolve the conflict."""
        if term_newer(term, self.term) or (term == self.term and not self.is_leader):
            self.lost_since_s = None
            self.lost_leader = None
            self._set(ROLE_LEADER, term % TERM_MOD, self.my_id, "claimed")

    # ---- internals ------------------------------------------------------------------------

    def _vouched(self, now_s: float) -> bool:
        """A fresh beacon from a follower of our leader, in our term, that is not itself in
        HANDOVER (nor AVOID/SAFE_HOLD, which hide it): that peer still hears the leader."""
        for p in self.peers.values():
            if (
                now_s - p.last_heard_s <= self.config.vouch_s
                and p.role == ROLE_FOLLOWER
                and p.term == self.term
                and p.leader == self.leader
                and p.mode in (MODE_NOMINAL, MODE_DEGRADED)
            ):
                return True
        return False

    def _leader_lost(self, now_s: float, reason: str) -> None:
        self.lost_reason = reason
        self._confirmed_s = None
        self.lost_since_s = now_s
        self.lost_leader = self.leader
        self.lost_term = self.term
        self.changes.append((reason, self.role, self.term, self.leader))

    def _consider_claim(self, sender: int, term: int, now_s: float) -> bool:
        """A leader's message (guidance or a LEADER beacon): adopt, refresh, or ignore it."""
        if term_newer(term, self.term):
            self._set(ROLE_FOLLOWER, term, sender, "higher_term")
            self._heard_leader(now_s)
            return True
        if term != self.term:
            return False
        if sender == self.leader:
            if self.is_leader:
                return sender == self.my_id
            if self.lost_since_s is not None and self.lost_leader == sender:
                if self.resigned_at_s is not None or self._resigned(sender):
                    return False
                # The "lost" leader is heard again in the same term: the lease lapsed in a
                # loss burst, not because the leader died.
                self.changes.append(("leader_heard_again", self.role, self.term, self.leader))
            self._heard_leader(now_s)
            return True
        # Same term, different claimant: highest score, then lowest id.
        if (
            self.leader == NO_LEADER
            or self.lost_leader == self.leader
            or self._clash_verdict(sender, self.leader, term, now_s) == sender
        ):
            new_role = ROLE_FOLLOWER if self.is_leader else self.role
            # The reason keeps its historical name: consumers clear tracks on it.
            self._set(new_role, term, sender, "lower_id_claimant")
            self._heard_leader(now_s)
            return True
        return False

    def _clash_verdict(self, a: int, b: int, term: int, now_s: float) -> int:
        """Which of the same-term claimants ``a`` (just heard) and ``b`` (ours) wins."""
        if self._clash_term != term:
            self._clash_term, self._clash_since_s = term, now_s
        for x, y in ((a, b), (b, a)):
            if self._stepped_down(x, term):
                return y
        step = self.config.clash_score_step
        id_only = now_s - self._clash_since_s > self.config.clash_s
        return clash_winner(
            a,
            b,
            score_class(self._score(a), step),
            score_class(self._score(b), step),
            id_only=id_only,
        )

    def _score(self, agent: int) -> float | None:
        if agent == self.my_id:
            return self.my_health
        p = self.peers.get(agent)
        return p.health if p is not None else None

    def _stepped_down(self, agent: int, term: int) -> bool:
        """The latest beacon of ``agent`` shows it following someone else in ``term``."""
        if agent == self.my_id:
            return False
        p = self.peers.get(agent)
        return (
            p is not None
            and p.term == term
            and p.role == ROLE_FOLLOWER
            and p.leader not in (agent, NO_LEADER)
        )

    def _resigned(self, peer: int) -> bool:
        p = self.peers.get(peer)
        return p is not None and p.role != ROLE_LEADER and p.mode == MODE_HANDOVER

    def _heard_leader(self, now_s: float) -> None:
        """The lease runs from the last message of the leader we follow (``now_s`` may be a
        delivery's arrival, earlier than a message handled before it in the same step)."""
        self.last_guidance_s = max(self.last_guidance_s, now_s)
        self.lost_since_s = None
        self.lost_leader = None

    def _set(self, role: int, term: int, leader: int, reason: str) -> None:
        old_role = self.role
        self.role, self.term, self.leader = role, term, leader
        self.changes.append((reason, old_role, term, leader))
