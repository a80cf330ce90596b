"""A real write of a tree that stops at its N-th file operation: it dies there (no cleanup, no
finally) or pauses until a line arrives on stdin. Run as a script:

    python tests/interrupted_write.py OUT SOURCE N die|pause [OPERATIONS]

writes the files of the tree SOURCE into OUT (regenerating SOURCE's top-level folders) with
`quadgen.files.write_tree`. OPERATIONS (comma-separated names of `os` functions) are what is
counted, by default every one that changes a file system or a file; N = 0 never stops. The last
line printed is the number of operations counted.
"""

import os
import sys
from pathlib import Path

from quadgen import files

CHANGING = ("open", "write", "pwrite", "fsync", "fchmod", "ftruncate", "replace", "rename", "unlink", "rmdir", "mkdir")


def main() -> None:
    out, source, stop_at, action = Path(sys.argv[1]), Path(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
    counted = sys.argv[5].split(",") if len(sys.argv) > 5 else CHANGING
    tree = {path: data.decode() for path, data in files.read_tree(source).items()}
    count = 0

    def stopping(name, original):
        def call(*args, **kwargs):
            nonlocal count
            count += 1
            if count == stop_at:
                if action == "die":
                    os._exit(9)
                print(f"paused before os.{name} (pid {os.getpid()})", flush=True)
                sys.stdin.readline()
            return original(*args, **kwargs)
        return call

    for name in counted:
        setattr(os, name, stopping(name, getattr(os, name)))
    files.write_tree(out, tree, replaced=sorted({path.split("/")[0] for path in tree}))
    print(count, flush=True)


if __name__ == "__main__":
    main()
