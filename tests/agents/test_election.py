"""Leadership without transport: leases, claims, term rules, convergence of two claimants."""

from __future__ import annotations

import random
from types import SimpleNamespace

from agents.election import (
    ElectionConfig,
    Leadership,
    clash_winner,
    rank_candidates,
    score_class,
)

CFG = ElectionConfig(lease_s=1.5, alive_s=1.5, claim_backoff_s=0.6, weak_health=0.35)


def guidance(term):
    return SimpleNamespace(term=term)


def state(term, role=0, leader=0, health=0.9, mode=0):
    return SimpleNamespace(term=term, role=role, leader=leader, health=health, mode=mode)


def test_rank_by_highest_health_then_lowest_id():
    assert rank_candidates({3: 0.9, 1: 0.9, 2: 0.95}, 0.35) == [2, 1, 3]
    # by class: a little more battery does not beat the follower nearest the leader
    assert rank_candidates({3: 0.64, 1: 0.62, 2: 0.63}, 0.35, step=0.1) == [1, 2, 3]
    assert rank_candidates({3: 0.9, 1: 0.62, 2: 0.63}, 0.35, step=0.1) == [3, 1, 2]
    assert rank_candidates({1: 0.2, 2: 0.9}, 0.35) == [2]  # weak ones only if nobody else
    assert rank_candidates({1: 0.2, 2: 0.1}, 0.35) == [1, 2]


def test_lease_expiry_then_best_candidate_claims_next_term():
    a = Leadership(my_id=1, start_leader=0, config=CFG)
    b = Leadership(my_id=2, start_leader=0, config=CFG)
    for t in (0.2, 0.4):
        for x in (a, b):
            x.on_guidance(0, guidance(0), t)
    a.on_state(2, state(0, health=0.8), 0.4)
    b.on_state(1, state(0, health=0.9), 0.4)
    a.tick(1.0, 0.9)
    assert not a.is_leader and a.has_valid_leader(1.0)
    # Peers keep beaconing, the leader is silent; they lost it too (HANDOVER beacons).
    a.on_state(2, state(0, health=0.8, mode=2), 1.8)
    b.on_state(1, state(0, health=0.9, mode=2), 1.8)
    a.tick(2.0, 0.9)  # lease (1.5 s) expired at 1.9 s
    b.tick(2.0, 0.8)
    assert a.is_leader and a.term == 1
    assert not b.is_leader  # rank 1 waits its back-off
    assert b.on_guidance(1, guidance(1), 2.05)
    assert b.leader == 1 and b.term == 1 and b.has_valid_leader(2.05)


def test_stale_term_guidance_is_ignored():
    a = Leadership(my_id=2, start_leader=0, config=CFG)
    assert a.on_guidance(1, guidance(3), 0.1)
    assert a.term == 3 and a.leader == 1
    assert not a.on_guidance(0, guidance(2), 0.2)
    assert a.leader == 1


def test_two_simultaneous_claimants_converge_on_the_lowest_id():
    """Both 1 and 2 claim term 1 (each thought it ranked first); followers and claimants hear
    each other in any order and end on one leader."""
    c1 = Leadership(my_id=1, start_leader=0, config=CFG)
    c2 = Leadership(my_id=2, start_leader=0, config=CFG)
    f3 = Leadership(my_id=3, start_leader=0, config=CFG)
    for x in (c1, c2, f3):
        x.on_peer_lost(0, 1.0)
    c1.tick(1.0, 0.9)
    c2.tick(1.0, 0.9)  # it heard nobody: it ranks itself first too
    assert c1.is_leader and c2.is_leader and c1.term == c2.term == 1
    # The follower hears 2 first, then 1.
    assert f3.on_guidance(2, guidance(1), 1.1)
    assert f3.leader == 2
    assert f3.on_guidance(1, guidance(1), 1.2)
    assert f3.leader == 1
    assert not f3.on_guidance(2, guidance(1), 1.3)  # the higher id no longer wins it back
    # The claimants hear each other.
    c1.on_guidance(2, guidance(1), 1.2)
    c2.on_guidance(1, guidance(1), 1.2)
    assert c1.is_leader and not c2.is_leader and c2.leader == 1


def test_higher_term_always_wins_even_over_a_lower_id():
    c1 = Leadership(my_id=1, start_leader=1, config=CFG)
    assert c1.is_leader
    c1.on_guidance(4, guidance(2), 0.5)
    assert not c1.is_leader and c1.leader == 4 and c1.term == 2


def test_term_comparison_wraps_at_16_bits():
    a = Leadership(my_id=1, start_leader=0, config=CFG)
    a.term = 65535
    assert a.on_guidance(3, guidance(0), 0.1)
    assert a.term == 0 and a.leader == 3


def test_weak_leader_resigns_on_purpose_and_followers_reselect_without_waiting():
    lead = Leadership(my_id=0, start_leader=0, config=CFG)
    lead.on_state(1, state(0, health=0.9), 0.0)
    lead.tick(0.1, 0.2)
    assert lead.is_leader  # not yet: health must stay low for weak_hold_s
    lead.on_state(1, state(0, health=0.9), 2.0)
    lead.tick(2.2, 0.2)
    assert not lead.is_leader and lead.in_handover
    f = Leadership(my_id=1, start_leader=0, config=CFG)
    f.on_guidance(0, guidance(0), 2.0)
    f.on_state(0, state(0, role=0, mode=2), 2.25)  # HANDOVER beacon from the old leader
    assert f.in_handover
    f.tick(2.3, 0.9)
    assert f.is_leader and f.term == 1
    lead.tick(2.4, 0.2)
    assert not lead.is_leader  # a resigned leader does not reclaim


def test_a_loss_burst_longer_than_the_lease_does_not_depose_a_live_leader_that_beacons():
    f = Leadership(my_id=1, start_leader=0, config=CFG)
    f.on_state(2, state(0, health=0.5), 0.0)
    for t in (0.3, 0.9, 1.4, 1.9, 2.5):  # guidance lost, LEADER beacons get through
        f.on_state(0, state(0, role=1), t)
        f.tick(t + 0.05, 0.9)
    assert not f.in_handover and f.leader == 0 and not f.is_leader


def test_liveliness_loss_of_the_leader_starts_reselection_at_once():
    f = Leadership(my_id=1, start_leader=0, config=CFG)
    f.on_guidance(0, guidance(0), 0.5)
    f.on_peer_lost(0, 0.6)
    assert f.in_handover and not f.has_valid_leader(0.6)
    f.tick(0.6, 0.9)
    assert f.is_leader and f.term == 1


def test_a_lapsed_lease_is_only_a_suspicion_while_a_peer_still_hears_the_leader():
    f = Leadership(my_id=1, start_leader=0, config=CFG)
    f.on_guidance(0, guidance(0), 0.0)
    for t in (1.6, 1.8, 2.0, 2.2):
        f.on_state(2, state(0, leader=0, mode=0, health=0.99), t)  # peer 2 still follows 0
        f.tick(t + 0.01, 0.9)
    assert f.in_handover and not f.is_leader  # suspicious, but no claim
    f.on_guidance(0, guidance(0), 2.3)  # the burst ends
    assert not f.in_handover and f.leader == 0 and f.term == 0


def test_vouching_never_keeps_a_silent_leader_beyond_max_silence():
    cfg = ElectionConfig(lease_s=1.5, vouch_s=0.45, max_silence_s=3.0)
    f = Leadership(my_id=1, start_leader=0, config=cfg)
    f.on_guidance(0, guidance(0), 0.0)
    t = 1.6
    while t < 3.2:
        f.on_state(2, state(0, leader=0, mode=0, health=0.5), t)
        f.tick(t + 0.01, 0.9)
        t += 0.2
    assert f.is_leader and f.term == 1


def _claim_pair(h1, h2):
    """Agents 1 and 2 both claim term 1 after leader 0 vanished; each knows the other's
    health from a beacon heard before the claim."""
    c1 = Leadership(my_id=1, start_leader=0, config=CFG)
    c2 = Leadership(my_id=2, start_leader=0, config=CFG)
    c1.on_state(2, state(0, health=h2, mode=2), 0.9)
    c2.on_state(1, state(0, health=h1, mode=2), 0.9)
    c1.tick(0.95, h1)
    c2.tick(0.95, h2)
    c1.force_claim(1)
    c2.force_claim(1)
    assert c1.is_leader and c2.is_leader and c1.term == c2.term == 1
    return c1, c2


def test_same_term_clash_is_won_by_the_healthier_claimant_at_both():
    c1, c2 = _claim_pair(0.55, 0.9)
    c1.on_state(2, state(1, role=1, leader=2, health=0.9), 1.0)
    c1.on_guidance(2, guidance(1), 1.0)
    c2.on_state(1, state(1, role=1, leader=1, health=0.55), 1.0)
    c2.on_guidance(1, guidance(1), 1.0)
    assert not c1.is_leader and c1.leader == 2
    assert c2.is_leader and c2.leader == 2
    # A follower that knows both healths picks the same one, in either order of arrival.
    for order in ((1, 2), (2, 1)):
        f = Leadership(my_id=3, start_leader=0, config=CFG)
        f.on_state(1, state(1, role=1, leader=1, health=0.55), 1.0)
        f.on_state(2, state(1, role=1, leader=2, health=0.9), 1.0)
        for sender in order:
            f.on_guidance(sender, guidance(1), 1.1)
        assert f.leader == 2 and f.term == 1


def test_same_term_clash_with_equal_health_is_won_by_the_lowest_id():
    c1, c2 = _claim_pair(0.8, 0.8)
    c1.on_state(2, state(1, role=1, leader=2, health=0.81), 1.0)
    c2.on_state(1, state(1, role=1, leader=1, health=0.8), 1.0)
    assert c1.is_leader and c1.leader == 1
    assert not c2.is_leader and c2.leader == 1


def test_a_clash_with_an_unknown_score_falls_back_to_the_lowest_id():
    assert clash_winner(1, 2, None, 9) == 1
    assert clash_winner(3, 2, 7, 9) == 2
    assert clash_winner(3, 2, 9, 7) == 3
    assert clash_winner(3, 2, 9, 7, id_only=True) == 2
    assert score_class(0.91, 0.1) == score_class(0.95, 0.1) != score_class(0.85, 0.1)


def test_a_long_disagreement_ends_on_the_lowest_id():
    """Each claimant believes it is healthier (stale views): after clash_s both apply the id
    rule, so the split ends."""
    c1, c2 = _claim_pair(0.9, 0.9)
    c1.tick(1.0, 0.9)
    c2.tick(1.0, 0.9)
    c1.on_state(2, state(1, role=1, leader=2, health=0.5), 1.0)  # c1 thinks 2 is weak
    c2.on_state(1, state(1, role=1, leader=1, health=0.5), 1.0)  # c2 thinks 1 is weak
    assert c1.is_leader and c2.is_leader
    t = 1.0 + CFG.clash_s + 0.1
    c1.on_guidance(2, guidance(1), t)
    c2.on_guidance(1, guidance(1), t)
    assert c1.is_leader and not c2.is_leader and c2.leader == 1


def test_two_claimants_that_each_stepped_down_for_the_other_resolve_on_the_lower_id():
    c1, c2 = _claim_pair(0.8, 0.8)
    c1._set(0, 1, 2, "lower_id_claimant")  # both deferred (views crossed in flight)
    c2._set(0, 1, 1, "lower_id_claimant")
    c2.on_state(1, state(1, role=0, leader=2, health=0.8), 1.2)
    assert not c2.is_leader  # the higher id waits
    c1.on_state(2, state(1, role=0, leader=1, health=0.8), 1.2)
    assert c1.is_leader and c1.term == 1
    c2.on_state(1, state(1, role=1, leader=1, health=0.8), 1.3)
    assert not c2.is_leader and c2.leader == 1 and c2.has_valid_leader(1.3)


def _beacon(x: Leadership):
    return state(
        x.term, role=x.role, leader=x.leader, health=x.my_health or 0.0, mode=2 * x.in_handover
    )


def test_two_claimants_under_loss_converge_on_one_leader():
    """Five agents, leader 0 gone, 1 and 2 claim term 1 at once; 30 % loss on every link and
    drifting health. Within a few seconds everyone follows the same leader in the same term,
    and it is the healthier claimant when the health gap is clear."""
    for seed in range(12):
        rng = random.Random(seed)
        base = {1: 0.55, 2: 0.9, 3: 0.7, 4: 0.7}
        agents = {i: Leadership(my_id=i, start_leader=0, config=CFG) for i in base}
        for x in agents.values():
            x.on_peer_lost(0, 0.5)
            x.tick(0.5, base[x.my_id])
        agents[1].force_claim(1)
        agents[2].force_claim(1)
        t = 0.5
        while t < 12.0:
            t = round(t + 0.1, 3)
            for i, x in agents.items():
                x.tick(t, base[i] + rng.uniform(-0.02, 0.02))
            msgs = [(i, _beacon(x), x.is_leader) for i, x in agents.items()]
            for i, beacon, leads in msgs:
                for j, y in agents.items():
                    if j == i or rng.random() < 0.3:
                        continue
                    y.on_state(i, beacon, t)
                    if leads and rng.random() < 0.7:
                        y.on_guidance(i, guidance(beacon.term), t)
        leaders = [i for i, x in agents.items() if x.is_leader]
        assert len(leaders) == 1, (seed, leaders)
        assert {x.leader for x in agents.values()} == set(leaders), seed
        assert len({x.term for x in agents.values()}) == 1, seed
        assert leaders == [2], seed
