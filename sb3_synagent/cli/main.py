"""The ``synagent`` command: one sub-command module per area."""

from __future__ import annotations

import argparse
import logging
import sys
import traceback
from collections.abc import Sequence

from sb3_synagent import __version__
from sb3_synagent.cli import (
    data,
    evaluate,
    play,
    retarget,
    smoothnet,
    stage1,
    stage2,
    stage3,
    steering,
    train,
)


class UserError(Exception):
    """A problem the user can fix; printed without a traceback."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="synagent", description="SynAgent: cooperative humanoid manipulation on SB3."
    )
    parser.add_argument("--version", action="version", version=f"sb3-synagent {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", required=True)
    data.register(sub)
    play.register(sub)
    retarget.register(sub)
    smoothnet.register(sub)
    train.register(sub)
    stage1.register(sub)
    stage2.register(sub)
    stage3.register(sub)
    steering.register(sub)
    evaluate.register(sub)
    return parser


def _one_line(exc: BaseException) -> str:
    msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
    return str(msg)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command; a problem the user can fix is one line on stderr and exit code 2
    (with ``-v`` also its traceback), Ctrl-C exits with 130."""
    import pickle
    import zipfile

    from sb3_synagent.common.schema import ConfigValueError

    args = build_parser().parse_args(argv)
    from sb3_synagent.common.provenance import git_revision

    git_revision()  # the code this process runs, before the checkout can move on
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    user_errors = (
        UserError,
        ConfigValueError,
        FileNotFoundError,
        FileExistsError,
        KeyError,
        ValueError,
        PermissionError,
        NotADirectoryError,
        IsADirectoryError,
        zipfile.BadZipFile,
        pickle.UnpicklingError,
        EOFError,
    )
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt as exc:
        text = str(exc) if str(exc) else "interrupted"
        print(f"\n{text}", file=sys.stderr)
        return 130
    except user_errors as exc:
        if args.verbose:
            traceback.print_exc()
        print(f"error: {_one_line(exc)}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
