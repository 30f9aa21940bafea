"""`--set field=value` on a command line: any `ChainEnvConfig` field, typed by the field, helped by its metadata.

The main job, `python -m evaluation sweep/compare` and `training.train_ppo` share it, so a modelling experiment
(another speed, another IR count) runs through the same tools and lands in the same stored keys.
"""

from __future__ import annotations

import argparse
import dataclasses
import typing
from typing import Any

import chainenv

NONE_TEXT = "none"  # the value text of None, for the one optional field (prey_distance)
SHORT_USAGE = "%(prog)s [options] (--help lists them)"
"""The usage line of commands with many options, so that a usage error is two lines, not a screen."""


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Defaults in the option help, and the field list of the epilog kept as written."""


def _field_types() -> dict[str, Any]:
    return typing.get_type_hints(chainenv.ChainEnvConfig)


def fields_help() -> str:
    """One line per config field: name, type, default and the help text from the field's own metadata."""
    types = _field_types()
    lines = ["config fields for --set FIELD=VALUE (chainenv.ChainEnvConfig):"]
    for f in dataclasses.fields(chainenv.ChainEnvConfig):
        kind = getattr(types[f.name], "__name__", str(types[f.name]))
        lines.append(f"  {f.name} ({kind}, default {f.default!r}): {f.metadata['help']}")
    return "\n".join(lines)


def parse_override(text: str) -> tuple[str, Any]:
    """'max_speed=0.25' -> ('max_speed', 0.25), converted with the field's type; a bad name or value says why."""
    name, eq, value = text.partition("=")
    name = name.strip()
    if not eq or not name:
        raise argparse.ArgumentTypeError(f"{text!r} is not FIELD=VALUE, e.g. max_speed=0.25")
    types = _field_types()
    if name not in types:
        try:
            chainenv.make_config(**{name: value})  # raises, naming the nearest valid field
        except ValueError as error:
            raise argparse.ArgumentTypeError(str(error)) from None
    kind = types[name]
    optional = type(None) in typing.get_args(kind)
    if optional and value.strip().lower() == NONE_TEXT:
        return name, None
    base = next((t for t in typing.get_args(kind) if t is not type(None)), kind)
    try:
        return name, base(value)
    except ValueError:
        expected = f"{base.__name__}{' or none' if optional else ''}"
        raise argparse.ArgumentTypeError(f"config field {name!r}: {value!r} is not a valid {expected}") from None


def add_set_option(parser: argparse.ArgumentParser, owned: dict[str, str]) -> None:
    """Add `--set FIELD=VALUE` (repeatable) and the field list as the epilog; `owned` maps the fields this command
    sets through its own options to those options (they are refused in --set)."""
    taken = ", ".join(f"{name} ({option})" for name, option in owned.items())
    parser.add_argument("--set", action="append", type=parse_override, default=[], metavar="FIELD=VALUE",
                        dest="config_set",
                        help="change a chainenv config field, e.g. --set max_speed=0.25 (repeatable; the fields are "
                             f"listed below; set by this command's own options: {taken})")
    parser.epilog = fields_help()


def overrides_from(parser: argparse.ArgumentParser, args: argparse.Namespace, owned: dict[str, str]) -> dict[str, Any]:
    """The --set pairs as a dict; a field given twice, or owned by one of this command's options, is a usage error."""
    result: dict[str, Any] = {}
    for name, value in args.config_set:
        if name in owned:
            parser.error(f"argument --set: {name} is set by {owned[name]} here")
        if name in result:
            parser.error(f"argument --set: {name} given twice ({result[name]!r} and {value!r})")
        result[name] = value
    return result
