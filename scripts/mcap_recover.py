#!/usr/bin/env python3
"""Repair a cut-short MCAP log (e.g. NAME.mcap.partial left by a killed run) into a valid
one, losing at most the chunk that was being written.

Example:
  python scripts/mcap_recover.py runs/x/log.mcap.partial runs/x/log.mcap
"""

import sys

from diagrams.cli import existing_file, script_parser, writable_file
from diagrams.logs.mcap_file import LoggingError, recover_log


def main(argv=None) -> int:
    parser = script_parser(__doc__)
    parser.add_argument("source", type=existing_file, help="the damaged file")
    parser.add_argument("target", type=writable_file, help="the repaired file to write")
    args = parser.parse_args(argv)
    args.target.parent.mkdir(parents=True, exist_ok=True)
    try:
        counts = recover_log(args.source, args.target)
    except LoggingError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(
        f"recovered {counts['messages']} messages on {counts['channels']} channels "
        f"and {counts['metadata']} metadata records into {args.target}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
