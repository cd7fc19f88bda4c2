"""The ``cohesive-rheology`` parser for sphinx-argparse, with its help texts made safe for reST.

Help strings are written for the terminal (``Bo*``, ``data/dem/*.csv``); reST would read a
``*`` as the start of emphasis.  :func:`parser` returns the package's parser with every ``*``
of the help texts, descriptions and epilogs escaped; the command line itself is unchanged.
"""

from __future__ import annotations

import argparse


def _escape(text):
    return text.replace("*", r"\*") if isinstance(text, str) else text


def _walk(p: argparse.ArgumentParser, seen: set[int]) -> None:
    if id(p) in seen:
        return
    seen.add(id(p))
    p.description = _escape(p.description)
    p.epilog = _escape(p.epilog)
    for action in p._actions:
        action.help = _escape(action.help)
        if isinstance(action, argparse._SubParsersAction):
            for choice in action._choices_actions:
                choice.help = _escape(choice.help)
            for sub in action.choices.values():
                _walk(sub, seen)


def parser() -> argparse.ArgumentParser:
    """``cohesive_rheology.cli.build_parser()`` with reST-safe help texts."""
    from cohesive_rheology.cli import build_parser

    p = build_parser()
    _walk(p, set())
    return p
