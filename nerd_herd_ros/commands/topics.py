"""``nerd_herd topics``: print the topic contract (the README's table)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("topics", help="print the topic contract as a markdown table",
                       description="Print every topic of the fleet: name, type, direction, QoS, rate, frame.")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from nerd_herd_ros.topics import markdown_table

    print(markdown_table())
    return 0
