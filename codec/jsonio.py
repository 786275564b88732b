"""Messages as JSON-ready dicts and back, for the inspector (``python -m codec``).

A dict names its message in ``"type"`` (``"Guidance"`` or ``"State"``); enums are written by
name (``"role": "LEADER"``) and read by name or number; points, footprints and border runs are
lists of pairs. ``from_dict`` raises :class:`JsonMessageError` naming the field that is wrong.
"""

from __future__ import annotations

from codec.messages import GnssStatus, Guidance, Mode, Polyline, Pose, Role, State

__all__ = ["JsonMessageError", "from_dict", "to_dict"]

_ENUMS = {"role": Role, "mode": Mode, "gnss": GnssStatus}


class JsonMessageError(ValueError):
    """A JSON message is not a message (the text names the field)."""


def to_dict(msg: Guidance | State) -> dict:
    """``msg`` as plain JSON types."""
    out: dict = {"type": type(msg).__name__}
    for name in msg.__dataclass_fields__:
        value = getattr(msg, name)
        if isinstance(value, Pose):
            value = {k: getattr(value, k) for k in value.__dataclass_fields__}
        elif name == "polylines":
            value = [
                {
                    "points": [list(p) for p in pl.points],
                    "closed": pl.closed,
                    "border": [list(b) for b in pl.border],
                }
                for pl in value
            ]
        elif name == "footprint":
            value = [list(p) for p in value]
        elif name in _ENUMS:
            value = _ENUMS[name](value).name
        out[name] = value
    return out


def _pairs(value, field: str, kind=float) -> tuple:
    if not isinstance(value, list | tuple):
        raise JsonMessageError(f"{field}: want a list of pairs, got {type(value).__name__}")
    out = []
    for i, pair in enumerate(value):
        if not isinstance(pair, list | tuple) or len(pair) != 2:
            raise JsonMessageError(f"{field}[{i}]: want a pair, got {pair!r}")
        try:
            out.append((kind(pair[0]), kind(pair[1])))
        except (TypeError, ValueError):
            raise JsonMessageError(f"{field}[{i}]: want two numbers, got {pair!r}") from None
    return tuple(out)


def from_dict(d: dict) -> Guidance | State:
    """The message a :func:`to_dict` dict describes (JsonMessageError names a bad field; the
    codec's own range checks come later, from ``codec.encode``)."""
    if not isinstance(d, dict):
        raise JsonMessageError(f"want a JSON object, got {type(d).__name__}")
    kinds = {"Guidance": Guidance, "State": State}
    cls = kinds.get(d.get("type"))
    if cls is None:
        raise JsonMessageError(f"type: want 'Guidance' or 'State', got {d.get('type')!r}")
    fields = dict(cls.__dataclass_fields__)
    unknown = sorted(set(d) - set(fields) - {"type"})
    if unknown:
        raise JsonMessageError(f"{unknown[0]}: not a field of {cls.__name__}")
    kw: dict = {}
    for name in fields:
        if name not in d:
            continue  # a missing field with no default is reported by the dataclass below
        value = d[name]
        if name == "pose":
            if not isinstance(value, dict):
                raise JsonMessageError("pose: want an object with x_m, y_m, z_m, yaw_rad")
            try:
                value = Pose(**{k: float(value[k]) for k in ("x_m", "y_m", "z_m", "yaw_rad")})
            except KeyError as exc:
                raise JsonMessageError(f"pose.{exc.args[0]}: missing") from None
            except (TypeError, ValueError):
                raise JsonMessageError("pose: every field must be a number") from None
        elif name == "polylines":
            if not isinstance(value, list):
                raise JsonMessageError("polylines: want a list")
            pls = []
            for i, pl in enumerate(value):
                if not isinstance(pl, dict) or "points" not in pl:
                    raise JsonMessageError(f"polylines[{i}]: want an object with points")
                pls.append(
                    Polyline(
                        _pairs(pl["points"], f"polylines[{i}].points"),
                        bool(pl.get("closed", False)),
                        _pairs(pl.get("border", []), f"polylines[{i}].border", int),
                    )
                )
            value = tuple(pls)
        elif name == "footprint":
            value = _pairs(value, "footprint")
        elif name in _ENUMS:
            enum = _ENUMS[name]
            try:
                value = enum[value] if isinstance(value, str) else enum(value)
            except (KeyError, ValueError):
                names = ", ".join(e.name for e in enum)
                raise JsonMessageError(f"{name}: want one of {names}, got {value!r}") from None
        kw[name] = value
    from dataclasses import MISSING

    missing = [
        n for n, f in fields.items()
        if n not in kw and f.default is MISSING and f.default_factory is MISSING
    ]  # fmt: skip
    if missing:
        raise JsonMessageError(f"{cls.__name__}: missing {', '.join(missing)}")
    return cls(**kw)
