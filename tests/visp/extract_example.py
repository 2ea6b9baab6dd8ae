#!/usr/bin/env python3
"""Writes the first \\code ... \\endcode block of a header's comments as a C++ source file, so
that the examples in the class comments are compiled and run by the tests."""
import re
import sys


def main(header: str, out: str) -> int:
    lines, inside = [], False
    with open(header, encoding="utf-8") as f:
        for line in f:
            if re.match(r"^\s*\*\s*\\code\s*$", line):
                inside = True
            elif re.match(r"^\s*\*\s*\\endcode\s*$", line):
                break
            elif inside:
                lines.append(re.sub(r"^\s*\* ?", "", line.rstrip("\n")))
    if not lines:
        print(f"{header}: no \\code block in a comment", file=sys.stderr)
        return 1
    with open(out, "w", encoding="utf-8") as f:
        f.write(f"// Extracted from {header} by extract_example.py.\n")
        f.write("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
