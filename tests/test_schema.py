"""The one validation mechanism (xbar.schema): every rule it enforces, and its reference."""

from __future__ import annotations

from dataclasses import dataclass, field

import pytest

from xbar import schema, schemadoc
from xbar.errors import ConfigError
from xbar.schema import spec


@dataclass(frozen=True)
class Item:
    """One item."""

    count: int = field(metadata=spec("How many.", lo=1))
    order: str = field(default="index", metadata=spec("Order.", choices=("index", "shuffle")))


@dataclass(frozen=True)
class Doc:
    """A test record."""

    t_s: float = field(default=1.0, metadata=spec("A time.", unit="s", lo=0, lo_open=True))
    lo_V: float = field(default=-1.0, metadata=spec("Lower.", unit="V"))
    hi_V: float = field(default=1.0, metadata=spec("Upper.", unit="V"))
    total: float | None = field(
        default=None, metadata=spec("Total.", lo=0, lo_open=True, default_text="from the data")
    )
    seeds: tuple[int, ...] = field(
        default=(0,), metadata=spec("Seeds.", lo=0, min_items=1, unique=True)
    )
    items: tuple[Item, ...] = field(default=(), metadata=spec("Items."))

    def check(self) -> list[tuple[str, str]]:
        if not self.lo_V < self.hi_V:
            return [("lo_V", "must be below hi_V")]
        return []


def build(table: dict) -> Doc:
    return schema.build(Doc, table, source="f.toml", prefix="doc", error=ConfigError)


def test_defaults_and_conversion():
    d = build({"seeds": [3, 4], "items": [{"count": 2}], "total": 5})
    assert d.seeds == (3, 4) and isinstance(d.seeds, tuple)
    assert d.items == (Item(2, "index"),)
    assert d.total == 5.0 and isinstance(d.total, float)
    assert build({}).total is None
    assert build({"total": None}) == build({})  # a mapping built in Python may say None


@pytest.mark.parametrize(
    ("table", "path", "words"),
    [
        ({"t_z": 1.0}, "doc.t_z", "did you mean 't_s'"),
        ({"t_s": 0.0}, "doc.t_s", "must be > 0 s (got 0.0)"),
        ({"t_s": "1"}, "doc.t_s", "must be a number"),
        ({"seeds": []}, "doc.seeds", "at least 1 item"),
        ({"seeds": [1, 1]}, "doc.seeds", "more than once"),
        ({"seeds": [0, -1]}, "doc.seeds[1]", ">= 0"),
        ({"seeds": 3}, "doc.seeds", "must be an array"),
        ({"items": [{"count": 0}]}, "doc.items[0].count", ">= 1"),
        ({"items": [{"count": 1, "order": "random"}]}, "doc.items[0].order", "one of"),
        ({"items": [{}]}, "doc.items[0].count", "is required"),
        ({"lo_V": 2.0}, "doc.lo_V", "must be below hi_V"),
        ({"total": -1}, "doc.total", "> 0"),
    ],
)
def test_bad_input_names_field_and_rule(table, path, words):
    with pytest.raises(ConfigError) as err:
        build(table)
    assert err.value.field == path
    assert words in str(err.value)
    assert "f.toml" in str(err.value)


def test_validate_checks_a_record_built_in_python():
    schema.validate(Doc(), error=ConfigError)
    with pytest.raises(ConfigError, match="must be below hi_V"):
        schema.validate(Doc(lo_V=3.0), prefix="doc", error=ConfigError)
    with pytest.raises(ConfigError) as err:
        schema.validate(Doc(t_s=-1.0), prefix="doc", error=ConfigError)
    assert err.value.field == "doc.t_s"


def test_round_trip_through_to_mapping():
    d = build({"seeds": [1, 2], "items": [{"count": 3, "order": "shuffle"}], "t_s": 2.5})
    assert build(schema.to_mapping(d)) == d


def test_check_keys_hint():
    with pytest.raises(ConfigError, match="did you mean 'network'"):
        schema.check_keys({"netwrok": {}}, ["network", "data"], source="f.toml", error=ConfigError)
    assert schema.closest("stpd", ["stdp", "asp"]) == "; did you mean 'stdp'?"
    assert schema.closest("zzz", ["stdp"]) == ""


def test_reference_lists_every_field_with_unit_default_and_rule():
    text = schemadoc.reference(Doc, "doc")
    for name in ("t_s", "lo_V", "hi_V", "total", "seeds", "items"):
        assert f"`{name}`" in text
    assert "| `t_s` | number | 1 | s | > 0 | A time. |" in text
    assert "from the data" in text
    assert "### `[doc.items]`" in text and "`count`" in text and "required" in text
