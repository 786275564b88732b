"""Who may publish and subscribe what: the routers' access control, from the team's size.

``access_control(swarm, n_agents)`` is the ``access_control`` object of a router's Zenoh
configuration. Everything not allowed is denied (``default_permission: deny``), and the
subjects are the certificates' common names (``transport.pki``):

=================  =========================================================================
``agent-K``        puts ``state/K`` and ``guidance`` (and ``truth/K/**`` with ``truth=True``,
                   the simulator's out-of-band record); subscribes to ``guidance`` and
                   ``state/*``; holds the liveliness token ``alive/K`` and watches ``alive/*``
``ground``         subscribes to ``guidance`` and ``state/*`` and watches ``alive/*``; puts
                   nothing
``recorder``       a mission launcher: subscribes to ``truth/**``, ``guidance`` and
                   ``state/*``; puts nothing
``router``         another router of the mesh: everything under the swarm's keys, both ways
anyone else        nothing (and without a swarm certificate no TLS session at all)
=================  =========================================================================

A router checks what comes in from each link (``ingress``: a put, a subscription or a token
declared by that link's remote) and what it forwards to each link (``egress``). Zenoh matches
a subscription only against a rule whose key expression includes it, so the subscriptions the
team makes are listed exactly as the buses make them.
"""

from __future__ import annotations

from transport.pki import GROUND, RECORDER, ROUTER, agent_name
from transport.zenoh_config import KEY_ROOT

__all__ = ["access_control"]

_LIVELINESS = ["liveliness_token", "declare_liveliness_subscriber", "liveliness_query"]


def access_control(swarm: str, n_agents: int, *, truth: bool = True) -> dict:
    """The ``access_control`` configuration of a router of swarm ``swarm``."""
    p = f"{KEY_ROOT}/{swarm}/"
    radio_subs = [p + "guidance", p + "state/*"]
    rules: list[dict] = [
        {
            # both ways: a declared publisher sends only where it knows a subscriber, so the
            # router must pass the team's subscriptions on as well as take them
            "id": "subscribe-radio",
            "messages": ["declare_subscriber"],
            "permission": "allow",
            "key_exprs": radio_subs,
        },
        {
            "id": "truth-is-recorded",
            "messages": ["declare_subscriber"],
            "flows": ["egress"],
            "permission": "allow",
            "key_exprs": [p + "truth/**"],
        },
        {
            "id": "hear-radio",
            "messages": ["put"],
            "flows": ["egress"],
            "permission": "allow",
            "key_exprs": radio_subs,
        },
        {
            "id": "watch-alive",
            "messages": ["declare_liveliness_subscriber", "liveliness_query"],
            "permission": "allow",
            "key_exprs": [p + "alive/*"],
        },
        {
            "id": "hear-alive",
            "messages": ["liveliness_token"],
            "flows": ["egress"],
            "permission": "allow",
            "key_exprs": [p + "alive/*"],
        },
        {
            "id": "record-truth",
            "messages": ["declare_subscriber"],
            "flows": ["ingress"],
            "permission": "allow",
            "key_exprs": [p + "truth/**"],
        },
        {
            "id": "hear-truth",
            "messages": ["put"],
            "flows": ["egress"],
            "permission": "allow",
            "key_exprs": [p + "truth/**"],
        },
        {
            "id": "mesh",
            "messages": ["put", "declare_subscriber", *_LIVELINESS],
            "permission": "allow",
            "key_exprs": [p + "**"],
        },
    ]
    subjects = [
        {"id": GROUND, "cert_common_names": [GROUND]},
        {"id": RECORDER, "cert_common_names": [RECORDER]},
        {"id": ROUTER, "cert_common_names": [ROUTER]},
    ]
    policies = [
        {
            "rules": ["subscribe-radio", "hear-radio", "watch-alive", "hear-alive"],
            "subjects": [GROUND],
        },
        {
            "rules": [
                "subscribe-radio",
                "hear-radio",
                "watch-alive",
                "hear-alive",
                "record-truth",
                "hear-truth",
            ],
            "subjects": [RECORDER],
        },
        {"rules": ["mesh"], "subjects": [ROUTER]},
    ]
    for k in range(int(n_agents)):
        name = agent_name(k)
        speaks = [p + f"state/{k}", p + "guidance"]
        if truth:
            speaks += [p + f"truth/{k}", p + f"truth/{k}/**"]
        rules.append(
            {
                "id": f"{name}-speaks",
                "messages": ["put"],
                "flows": ["ingress"],
                "permission": "allow",
                "key_exprs": speaks,
            }
        )
        rules.append(
            {
                "id": f"{name}-alive",
                "messages": ["liveliness_token"],
                "flows": ["ingress"],
                "permission": "allow",
                "key_exprs": [p + f"alive/{k}"],
            }
        )
        subjects.append({"id": name, "cert_common_names": [name]})
        policies.append(
            {
                "rules": [
                    f"{name}-speaks",
                    f"{name}-alive",
                    "truth-is-recorded",
                    "subscribe-radio",
                    "hear-radio",
                    "watch-alive",
                    "hear-alive",
                ],
                "subjects": [name],
            }
        )
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    }
