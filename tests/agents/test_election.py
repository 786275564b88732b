"""Leadership without transport: leases, claims, term rules, convergence of two claimants."""

from __future__ import annotations

from types import SimpleNamespace

from agents.election import ElectionConfig, Leadership, rank_candidates

CFG = ElectionConfig(lease_s=1.5, alive_s=1.5, claim_backoff_s=0.6, weak_health=0.35)


def guidance(term):
    return SimpleNamespace(term=term)


def state(term, role=0, leader=0, health=0.9, mode=0):
    return SimpleNamespace(term=term, role=role, leader=leader, health=health, mode=mode)


def test_rank_by_highest_health_then_lowest_id():
    assert rank_candidates({3: 0.9, 1: 0.9, 2: 0.95}, 0.35) == [2, 1, 3]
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
