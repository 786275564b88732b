"""The link spec grammar: one string describes every impairment of a link.

Grammar (whitespace around separators is ignored)::

    spec   := "" | "none" | group (";" group)*
    group  := [model ":"] item ("," item)*
    model  := "bernoulli" | "ge"            (how ``loss`` in this group is read)
    item   := key "=" value

Keys, in any group (each at most once in a whole spec):

==========  =============================================  ==================================
key         value                                          meaning
==========  =============================================  ==================================
loss        probability (``0.1`` or ``10%``)               Bernoulli loss (or GE mean loss)
burst       number >= 1 (``ge:`` only)                     GE mean loss-burst length
p, r        probability (``ge:`` only)                     GE P(good→bad), P(bad→good)
1-h, 1-k    probability (``ge:`` only)                     GE loss in bad / good state
delay       time (``20ms``, ``0.02s``, ``500us``)          mean one-way delay
jitter      time                                           jitter (see ``DelaySpec``)
dist        uniform | normal | pareto | paretonormal       jitter distribution
corr        probability                                    correlation of successive delays
reorder     probability                                    netem ``reorder P``
gap         integer >= 1                                   netem ``gap N``
dup         probability                                    duplication
corrupt     probability                                    one random bit flipped
rate        rate (``250kbit``, ``1mbit``, ``30kbps``)      serialisation rate (tc units)
limit       integer >= 1                                   max copies in the link
==========  =============================================  ==================================

Rate units follow ``tc``: ``bit``, ``kbit``, ``mbit``, ``gbit`` are bits per second (powers of
1000), ``bps``, ``kbps``, ``mbps``, ``gbps`` are BYTES per second. ``ge:loss=0.2,burst=3`` is the
simple Gilbert model (see ``GilbertElliottLoss.from_loss_burst``);
``ge:p=..,r=..[,1-h=..][,1-k=..]`` gives netem's four parameters directly.
"""

from __future__ import annotations

import math
import re

from netem.params import (
    DELAY_DISTRIBUTIONS,
    BernoulliLoss,
    DelaySpec,
    GilbertElliottLoss,
    LinkSpec,
    ReorderSpec,
)

__all__ = ["SpecError", "parse_spec"]


class SpecError(ValueError):
    """A link spec that cannot be parsed; the message quotes the offending part."""


_MODELS = ("bernoulli", "ge")
_GE_KEYS = ("burst", "p", "r", "1-h", "1-k")
_KEYS = ("loss", *_GE_KEYS, "delay", "jitter", "dist", "corr", "reorder", "gap", "dup")
_KEYS = (*_KEYS, "corrupt", "rate", "limit")
_ALIASES = {"duplicate": "dup", "distribution": "dist", "correlation": "corr"}
_TIME_UNITS_S = {"us": 1e-6, "ms": 1e-3, "s": 1.0}
_RATE_UNITS_BPS = {
    "bit": 1.0,
    "kbit": 1e3,
    "mbit": 1e6,
    "gbit": 1e9,
    "bps": 8.0,
    "kbps": 8e3,
    "mbps": 8e6,
    "gbps": 8e9,
}
_NUMBER_UNIT = re.compile(r"^([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*([a-zA-Z%]*)$")


def _split_number(key: str, text: str) -> tuple[float, str]:
    match = _NUMBER_UNIT.match(text)
    if not match:
        raise SpecError(f"{key}={text!r}: not a number")
    value = float(match.group(1))
    if not math.isfinite(value):
        raise SpecError(f"{key}={text!r}: not a finite number")
    return value, match.group(2).lower()


def _prob(key: str, text: str) -> float:
    value, unit = _split_number(key, text)
    if unit == "%":
        value /= 100.0
    elif unit:
        raise SpecError(f"{key}={text!r}: a probability takes no unit but '%'")
    if not 0.0 <= value <= 1.0:
        raise SpecError(f"{key}={text!r}: a probability must be in [0, 1] (or 0-100%)")
    return value


def _time_s(key: str, text: str) -> float:
    value, unit = _split_number(key, text)
    if unit not in _TIME_UNITS_S:
        raise SpecError(f"{key}={text!r}: a time needs a unit (us, ms or s)")
    scale = _TIME_UNITS_S[unit]
    # divide rather than multiply so that "20ms" is exactly the float 0.02
    return value if scale == 1.0 else value / round(1.0 / scale)


def _rate_bps(key: str, text: str) -> float:
    value, unit = _split_number(key, text)
    if unit not in _RATE_UNITS_BPS:
        raise SpecError(f"{key}={text!r}: a rate needs a unit ({', '.join(_RATE_UNITS_BPS)})")
    if value <= 0.0:
        raise SpecError(f"{key}={text!r}: a rate must be > 0")
    return value * _RATE_UNITS_BPS[unit]


def _integer(key: str, text: str, minimum: int) -> int:
    if not re.fullmatch(r"[0-9]+", text) or int(text) < minimum:
        raise SpecError(f"{key}={text!r}: must be an integer >= {minimum}")
    return int(text)


def _collect(text: str) -> tuple[dict[str, str], str]:
    """Split the spec into {key: raw value} and the loss model name, checking the structure."""
    items: dict[str, str] = {}
    loss_model = "bernoulli"
    for raw_group in text.split(";"):
        group = raw_group.strip()
        if not group:
            raise SpecError(f"empty group in {text!r} (a stray ';'?)")
        model = "bernoulli"
        head, sep, rest = group.partition(":")
        if sep:
            model = head.strip().lower()
            if model not in _MODELS:
                raise SpecError(
                    f"{head.strip()!r}: unknown model (expected {' or '.join(_MODELS)})"
                )
            group = rest
        for raw_item in group.split(","):
            item = raw_item.strip()
            key, eq, value = item.partition("=")
            key = _ALIASES.get(key.strip().lower(), key.strip().lower())
            value = value.strip()
            if not eq or not key or not value:
                raise SpecError(f"{item!r}: expected key=value")
            if key not in _KEYS:
                raise SpecError(f"{key!r}: unknown key (known: {', '.join(_KEYS)})")
            if key in items:
                raise SpecError(f"{key!r}: given twice")
            if key in _GE_KEYS and model != "ge":
                raise SpecError(f"{key}={value}: only in a 'ge:' group")
            if model == "ge" and key in (*_GE_KEYS, "loss"):
                loss_model = "ge"
            items[key] = value
    return items, loss_model


def _loss(items: dict[str, str], model: str) -> BernoulliLoss | GilbertElliottLoss | None:
    if model == "bernoulli":
        return BernoulliLoss(_prob("loss", items["loss"])) if "loss" in items else None
    given = {k for k in ("loss", *_GE_KEYS) if k in items}
    if given <= {"loss", "burst"}:
        if given != {"loss", "burst"}:
            raise SpecError("ge: needs loss=P,burst=B or p=..,r=..[,1-h=..][,1-k=..]")
        loss = _prob("loss", items["loss"])
        burst, unit = _split_number("burst", items["burst"])
        if unit:
            raise SpecError(f"burst={items['burst']!r}: a burst length takes no unit")
        try:
            return GilbertElliottLoss.from_loss_burst(loss, burst)
        except ValueError as exc:
            raise SpecError(f"ge:loss={items['loss']},burst={items['burst']}: {exc}") from None
    if given & {"loss", "burst"}:
        raise SpecError("ge: give either loss=,burst= or p=,r=,1-h=,1-k=, not a mix")
    if not {"p", "r"} <= given:
        raise SpecError("ge: p= and r= are both required (1-h and 1-k are optional)")
    return GilbertElliottLoss(
        p=_prob("p", items["p"]),
        r=_prob("r", items["r"]),
        loss_bad=_prob("1-h", items["1-h"]) if "1-h" in items else 1.0,
        loss_good=_prob("1-k", items["1-k"]) if "1-k" in items else 0.0,
    )


def _delay(items: dict[str, str]) -> DelaySpec:
    dist = items.get("dist", "uniform").lower().replace("-", "")
    if dist not in DELAY_DISTRIBUTIONS:
        raise SpecError(f"dist={items['dist']!r}: expected one of {', '.join(DELAY_DISTRIBUTIONS)}")
    delay_s = _time_s("delay", items["delay"]) if "delay" in items else 0.0
    jitter_s = _time_s("jitter", items["jitter"]) if "jitter" in items else 0.0
    corr = _prob("corr", items["corr"]) if "corr" in items else 0.0
    if corr >= 1.0:
        raise SpecError(f"corr={items['corr']!r}: must be < 1 (1 would freeze the delay)")
    if ("dist" in items or "corr" in items) and jitter_s == 0.0:
        raise SpecError("dist=/corr= shape the jitter: give jitter= too")
    return DelaySpec(delay_s=delay_s, jitter_s=jitter_s, dist=dist, corr=corr)


def parse_spec(text: str) -> LinkSpec:
    """Parse a link spec string (grammar in the module doc) into a frozen :class:`LinkSpec`.

    Parameters
    ----------
    text : str
        For example ``"loss=0.1"``, ``"ge:loss=0.2,burst=3;delay=5ms,jitter=2ms,dist=normal"``,
        ``"dup=0.01;corrupt=0.001;rate=250kbit"``. ``""`` and ``"none"`` give a perfect link.

    Returns
    -------
    LinkSpec

    Raises
    ------
    SpecError
        Naming the key, value or group that is wrong and why.
    """
    if not isinstance(text, str):
        raise SpecError(f"a link spec is a string, got {type(text).__name__}")
    stripped = text.strip()
    if stripped.lower() in ("", "none"):
        return LinkSpec()
    items, model = _collect(stripped)
    delay = _delay(items)
    reorder = None
    if "reorder" in items:
        gap = _integer("gap", items["gap"], 1) if "gap" in items else 1
        reorder = ReorderSpec(p=_prob("reorder", items["reorder"]), gap=gap)
        if delay.is_zero:
            raise SpecError(f"reorder={items['reorder']}: needs delay= (nothing to overtake)")
    elif "gap" in items:
        raise SpecError(f"gap={items['gap']}: only with reorder=")
    return LinkSpec(
        loss=_loss(items, model),
        delay=delay,
        reorder=reorder,
        dup=_prob("dup", items["dup"]) if "dup" in items else 0.0,
        corrupt=_prob("corrupt", items["corrupt"]) if "corrupt" in items else 0.0,
        rate_bps=_rate_bps("rate", items["rate"]) if "rate" in items else None,
        limit_pkts=_integer("limit", items["limit"], 1) if "limit" in items else 1000,
    )
