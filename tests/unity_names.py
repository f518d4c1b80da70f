#!/usr/bin/env python3
"""The test executables are unity builds (tests/CMakeLists.txt, DRIVEPOP_UNITY_TESTS): the test
files of a folder are compiled in batches, so two files of one folder must not define the same
name at file scope (a helper function, a constant, a struct). Which files share a batch depends
on the file list, so a clash may stay hidden until a file is added; this check finds every clash
in a folder at once. Usage: unity_names.py TESTS_DIR; exit 1 listing the clashes."""
import collections
import pathlib
import re
import sys

DEFINITION = re.compile(
    r"^(?:static |inline |constexpr |const )*[A-Za-z_][\w:<>,\s*&]*?[\s*&]([A-Za-z_]\w*)\s*[(={;]")
TYPE = re.compile(r"^(?:struct|class|enum class|enum)\s+(\w+)")
NOT_A_DEFINITION = ("TEST", "namespace", "using", "return", "#", "}")


def file_scope_names(path):
    for line in path.read_text().splitlines():
        if line.startswith(NOT_A_DEFINITION):
            continue
        m = DEFINITION.match(line) or TYPE.match(line)
        if m:
            yield m.group(1)


def main(tests_dir):
    clashes = []
    for folder in sorted(p for p in pathlib.Path(tests_dir).iterdir() if p.is_dir()):
        where = collections.defaultdict(set)
        for f in folder.rglob("*_test.cpp"):
            for name in file_scope_names(f):
                where[name].add(str(f.relative_to(tests_dir)))
        clashes += [f"{name}: {', '.join(sorted(fs))}" for name, fs in sorted(where.items())
                    if len(fs) > 1]
    for c in clashes:
        print(f"defined at file scope in more than one test file of a folder: {c}")
    return 1 if clashes else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
