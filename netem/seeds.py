"""Seeds that are the same in every process, every run and every Python version.

Python's ``hash()`` of a string is salted per process (PYTHONHASHSEED), so it must never feed a
seed: a swarm of processes has to agree on each link's randomness. These use BLAKE2b instead.
"""

from __future__ import annotations

import hashlib

__all__ = ["link_seed", "substream_seed"]

_MASK_63 = (1 << 63) - 1


def _digest_int(data: bytes) -> int:
    # 63 bits: a non-negative int that numpy, random.Random and C int64 all accept
    return int.from_bytes(hashlib.blake2b(data, digest_size=8).digest(), "big") & _MASK_63


def link_seed(base_seed: int, sender_id: int, receiver_id: int) -> int:
    """The seed of the directed link ``sender_id`` → ``receiver_id`` in a run seeded ``base_seed``.

    Parameters
    ----------
    base_seed, sender_id, receiver_id : int
        Any integers (negative and large values are fine).

    Returns
    -------
    int
        In [0, 2**63). Distinct for (a, b) and (b, a); stable across processes and platforms.
    """
    payload = b"emberline.netem.link\x00" + b"\x00".join(
        str(int(v)).encode("ascii") for v in (base_seed, sender_id, receiver_id)
    )
    return _digest_int(payload)


def substream_seed(seed: int, name: str) -> int:
    """An independent seed for one model (``"loss"``, ``"delay"``, ...) of a link seeded ``seed``.

    Giving each model its own stream keeps, say, the loss pattern of a link unchanged when
    duplication is switched on.
    """
    return _digest_int(
        b"emberline.netem.stream\x00" + str(int(seed)).encode() + b"\x00" + name.encode()
    )
