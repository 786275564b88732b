"""Link impairment for Emberline's radio links: loss, delay, reordering, duplication, corruption
and rate limits, seeded per directed link, sans-I/O (time is an argument).

Typical use on a receive path::

    spec = netem.parse_spec("ge:loss=0.2,burst=3;delay=5ms,jitter=2ms,dist=normal")
    link = netem.Link(spec, netem.link_seed(run_seed, sender_id, receiver_id))
    link.offer(payload, now_s)
    for data in link.poll(now_s): ...

No dependency on Zenoh or on any other package of the project.
"""

from netem.link import Link, LinkStats
from netem.params import (
    DELAY_DISTRIBUTIONS,
    BernoulliLoss,
    DelaySpec,
    GilbertElliottLoss,
    LinkSpec,
    ReorderSpec,
)
from netem.seeds import link_seed, substream_seed
from netem.spec import SpecError, parse_spec
from netem.udp_relay import UdpRelay

__all__ = [
    "DELAY_DISTRIBUTIONS",
    "BernoulliLoss",
    "DelaySpec",
    "GilbertElliottLoss",
    "Link",
    "LinkSpec",
    "LinkStats",
    "ReorderSpec",
    "SpecError",
    "UdpRelay",
    "link_seed",
    "parse_spec",
    "substream_seed",
]
