"""``eigenbody config``: print (and check) the effective configuration."""

from __future__ import annotations

import argparse

NAME = "config"
HELP = "print the effective stage configuration (defaults, a --config file, options) and check it"
DESCRIPTION = (
    "Print every stage parameter as the pipeline would use it: the parameters dataclasses' "
    "defaults, overridden by a --config file, overridden by options. Use it to write a config "
    "file to edit, or to check one (an unknown key is an error naming the file and key)."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    from eigenbody.config import add_config_arguments

    p.add_argument("--dump", action="store_true", help="print the configuration (the default action)")
    p.add_argument("--format", choices=("toml", "json", "markdown"), default="toml",
                   help="output format (default: toml; markdown: a table per section with each field's help, "
                        "as in docs/)")
    p.add_argument("--section", action="append", metavar="NAME",
                   help="print only this section (repeatable; default: all)")
    add_config_arguments(p)


def run(args: argparse.Namespace) -> int:
    from eigenbody.config import config_from_args, dump_config

    print(dump_config(config_from_args(args), args.format, args.section), end="")
    return 0
