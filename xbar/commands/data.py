"""``xbar data fetch mnist DIR``: download MNIST with a SHA-256 check."""

from __future__ import annotations

import argparse
from pathlib import Path

from xbar.commands.argtypes import ACTION_METAVAR


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``data fetch`` to the ``xbar`` parser."""
    data = subparsers.add_parser("data", help="fetch data sets (MNIST)")
    sub = data.add_subparsers(dest="data_command", metavar=ACTION_METAVAR)
    data.set_defaults(func=lambda args: (data.print_help(), 2)[1])
    f = sub.add_parser(
        "fetch",
        help="download a data set and check its SHA-256",
        description="Download the data set NAME into DIR and check each file's SHA-256; files "
        "already there and valid are kept.",
    )
    f.add_argument("name", choices=["mnist"], metavar="NAME", help="data set name: mnist")
    f.add_argument("dir", type=Path, metavar="DIR", help="destination folder (created)")
    f.add_argument(
        "--base-url",
        metavar="URL",
        default=None,
        help="folder URL holding the files (http://, https:// or file://); "
        "default: a public MNIST mirror",
    )
    f.add_argument(
        "--force",
        action="store_true",
        help="download even if present and valid (default: keep valid files)",
    )
    f.set_defaults(func=cmd_fetch)


def cmd_fetch(args: argparse.Namespace) -> int:
    """Handler of ``xbar data fetch``."""
    from xbar.data.fetch import MNIST_BASE_URL, fetch_mnist

    paths = fetch_mnist(args.dir, base_url=args.base_url or MNIST_BASE_URL, force=args.force)
    for p in paths:
        print(f"ok {p}")
    print(f"use it with: --data mnist:{args.dir}")
    return 0
