"""The configuration reference, generated from the records that validate every file.

Every field a user may write in an experiment config, an array config, a sweep
file or a device card is a field of a record in :mod:`xbar.schema`'s sense,
carrying its meaning, unit and allowed range.  :func:`config_reference` writes
them all as Markdown; ``xbar config reference --out docs/config-reference.md``
regenerates the shipped copy, and a test checks that it is current.
"""

from __future__ import annotations

from xbar.schemadoc import file_reference, reference

_HEADER = """\
# Configuration reference

Every key of every file xbar reads, with its type, default, unit and allowed
range. Generated from the records that validate the files (`xbar/schema.py`):
do not edit by hand; regenerate with

    xbar config reference --out docs/config-reference.md

An unknown key, a value out of range or a value of the wrong type is refused
before any work starts, with the file, the dotted key and the rule, e.g.
`c.toml: network.t_present_s must be > 0 s (got -0.35)`. `xbar config check FILE`
validates a file without running it.
"""


def _experiment() -> str:
    from xbar.experiments.config import TABLES
    from xbar.learning.rules import REGISTRY
    from xbar.synapses.config import SynapseConfig

    parts = [
        "## Experiment config (`xbar run CONFIG`)\n",
        "Tables `[experiment]`, `[data]`, `[network]`, one table per learning rule "
        "(`[stdp]`, `[powerlaw]`, `[asp]`), one or more `[[tasks]]`, `[output]`, and "
        "optionally `[synapses]` (a device crossbar as the weight store; left out, the "
        "synapses are ideal). Relative paths are relative to the config file's folder. "
        "The `[run]` table is what `xbar run` writes into a results folder's `config.toml`; "
        "it is checked and otherwise ignored.\n",
    ]
    for name, cls in TABLES.items():
        parts.append(reference(cls, "[tasks]" if name == "tasks" else name))
    for name, entry in REGISTRY.items():
        parts.append(reference(entry.params, name))
    parts.append(reference(SynapseConfig, "synapses"))
    return "\n".join(parts)


def _array() -> str:
    from xbar.array.config import ArrayFile

    return "\n".join(
        [
            "## Array config (`xbar array solve|irdrop CONFIG`, `xbar netlist CONFIG`)\n",
            "Relative paths are relative to the config file's folder.\n",
            file_reference(ArrayFile),
        ]
    )


def _sweep() -> str:
    from xbar.sweeps.jobs import DeviceJobFile
    from xbar.sweeps.spec import SweepTable

    return "\n".join(
        [
            "## Sweep file (`xbar sweep SWEEP --out DIR`)\n",
            "A `[sweep]` table and an `[axes]` table. Each key of `[axes]` is a dotted path "
            "into the base config (or several paths joined by commas, varied together) and "
            "its value a list, `{start, stop, num, log}` or `{start, stop, step}`; every "
            "point's config is validated by the rules of its kind before anything runs.\n",
            reference(SweepTable, "sweep"),
            'The base of a `kind = "run"` sweep is an experiment config and that of '
            '`kind = "array"` an array config (above); that of `kind = "device"` is a '
            "device job:\n",
            file_reference(DeviceJobFile),
        ]
    )


def _card() -> str:
    from xbar.devices.cards import Card

    return "\n".join(
        [
            "## Device card (`device_models/*.toml`, `xbar devices`)\n",
            "A card has `[card]` and the table of its model (`[sno]`, `[rram]` or `[spin]`); "
            "`[read]`, `[pulse]` and `[variability]` are optional.\n",
            file_reference(Card),
        ]
    )


def config_reference() -> str:
    """The whole configuration reference as Markdown (``docs/config-reference.md``)."""
    body = "\n".join([_HEADER, _experiment(), _array(), _sweep(), _card()])
    lines = [line.rstrip() for line in body.splitlines()]
    while lines and not lines[-1]:
        lines.pop()
    out: list[str] = []
    for line in lines:  # one blank line between blocks
        if line or (out and out[-1]):
            out.append(line)
    return "\n".join(out) + "\n"
