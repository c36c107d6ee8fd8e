"""Command-line options the commands share, each declared once with its help (``mixmedia render``, ``mixmedia
filter``, ``python -m mixmedia.addon.render``)."""

from __future__ import annotations

import argparse

from ...engine.errors import MixmediaError
from ...engine.runtime.tiles import DEFAULT_SHARE, limit_memory, parse_memory


class MaxMemoryAction(argparse.Action):
    """A command line's ``--max-memory 2GB``: :func:`limit_memory` for the process; a bad size is a usage error."""

    def __call__(self, parser, namespace, value, option_string=None):
        try:
            limit_memory(parse_memory(value))
        except MixmediaError as error:
            raise argparse.ArgumentError(self, str(error)) from None
        setattr(namespace, self.dest, value)


#: ``parser.add_argument("--max-memory", **MAX_MEMORY_OPTION)``.
MAX_MEMORY_OPTION = dict(action=MaxMemoryAction, metavar="SIZE",
                         help=f"memory a render may use, e.g. 2GB: sets the height of the bands the banded stages run in "
                              f"(default: {DEFAULT_SHARE * 100:.0f}%% of the machine's memory)")
