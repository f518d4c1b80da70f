#!/usr/bin/env python3
"""clang-tidy over every library and app source, skipping the translation units already found
clean with the same input.

Usage: scripts/tidy.py BUILD_DIR [JOBS]

BUILD_DIR holds compile_commands.json (a clang-14 configure). For each source the script
preprocesses it with its own compile command and hashes the result together with the
clang-tidy version and the committed .clang-tidy; a unit whose hash has a stamp in the cache
(DRIVEPOP_TIDY_CACHE, default ~/.cache/drivepop/tidy) passed clang-tidy before with exactly this
input and is not checked again. Every other unit is checked; a clean one gets its stamp, a
finding fails the run (exit 1) and is printed. The preprocessed text contains every header the
unit includes, so a change in any header of ours re-checks every unit that includes it.
DRIVEPOP_TIDY_CACHE=off checks every unit.
"""
import hashlib
import json
import os
import shlex
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

TIDY = "clang-tidy-14"
ROOTS = ("engine/src", "support/src", "population/src", "analysis/src", "app")


def sources(repo: Path):
    for root in ROOTS:
        yield from sorted((repo / root).rglob("*.cpp"))


def preprocess_command(entry):
    args = entry.get("arguments") or shlex.split(entry["command"])
    out = []
    skip = False
    for a in args:
        if skip:
            skip = False
            continue
        if a == "-o":
            skip = True
            continue
        if a == "-c":
            continue
        out.append(a)
    # ccache, when used as a launcher, is the first word: drop it.
    if out and os.path.basename(out[0]) == "ccache":
        out = out[1:]
    # -C keeps comments (NOLINT markers are in them); -P drops line markers, which name paths.
    return out + ["-E", "-C", "-P", "-o", "-"]


def key_of(entry, salt: bytes, repo: Path) -> str:
    """The unit's cache key, or "" when it cannot be preprocessed (then it is just checked)."""
    run = subprocess.run(preprocess_command(entry), cwd=entry["directory"], capture_output=True)
    if run.returncode != 0:
        return ""
    pre = run.stdout
    # The clone's own path (in __FILE__ and the like) does not change what clang-tidy finds.
    pre = pre.replace(str(repo).encode(), b"@REPO@")
    h = hashlib.sha256(salt)
    h.update(str(Path(entry["file"]).resolve().relative_to(repo)).encode())
    h.update(pre)
    return h.hexdigest()


def main() -> int:
    if len(sys.argv) < 2:
        print("usage: scripts/tidy.py BUILD_DIR [JOBS]", file=sys.stderr)
        return 2
    repo = Path(__file__).resolve().parent.parent
    build = Path(sys.argv[1]).resolve()
    jobs = int(sys.argv[2]) if len(sys.argv) > 2 else os.cpu_count() or 1
    db = {str(Path(e["file"]).resolve()): e
          for e in json.loads((build / "compile_commands.json").read_text())}
    version = subprocess.run([TIDY, "--version"], check=True, capture_output=True).stdout
    salt = version + (repo / ".clang-tidy").read_bytes()
    cache_setting = os.environ.get("DRIVEPOP_TIDY_CACHE", "")
    cache = None if cache_setting == "off" else Path(
        cache_setting or Path.home() / ".cache/drivepop/tidy")
    if cache:
        cache.mkdir(parents=True, exist_ok=True)

    def check(src: Path):
        entry = db.get(str(src.resolve()))
        if entry is None:
            return src, False, f"{src}: not in {build}/compile_commands.json\n", False
        key = key_of(entry, salt, repo) if cache else ""
        if key and (cache / key).exists():
            return src, True, "", True
        r = subprocess.run([TIDY, "-p", str(build), "--quiet",
                            "--extra-arg=-Wno-unknown-warning-option", str(src)],
                           capture_output=True, text=True)
        ok = r.returncode == 0
        if ok and key:
            (cache / key).touch()
        return src, ok, r.stdout + (r.stderr if not ok else ""), False

    failed, cached, total = 0, 0, 0
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        for src, ok, text, hit in pool.map(check, list(sources(repo))):
            total += 1
            cached += hit
            if not ok:
                failed += 1
                sys.stdout.write(text)
    print(f"tidy: {total} units, {total - cached} checked, {cached} unchanged since a clean "
          f"check, {failed} with findings")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
