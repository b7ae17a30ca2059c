#!/usr/bin/env python3
"""Checks Abseil's thread-safety annotations with clang's -Wthread-safety.

GCC ignores ABSL_GUARDED_BY and friends, so the project's own build never checks them. This
test re-parses (clang++ -fsyntax-only, no code generation) every translation unit that
uses them: each .cc that contains an annotation or includes a project header that does,
with the flags the build used (compile_commands.json), and fails on any thread-safety
diagnostic. A probe with a deliberate violation must be flagged, so the check cannot pass
vacuously.

    thread_safety_check.py BUILD_DIR/compile_commands.json SOURCE_DIR
"""
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile

ANNOTATION = re.compile(r"ABSL_(GUARDED_BY|PT_GUARDED_BY|EXCLUSIVE_LOCKS_REQUIRED|"
                        r"SHARED_LOCKS_REQUIRED|LOCKS_EXCLUDED|LOCK_RETURNED)")
FLAGS = ["-fsyntax-only", "-Wthread-safety", "-Werror=thread-safety",
         "-Wno-unknown-warning-option"]

PROBE = """
#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
class Counter {
 public:
  void Bump() { ++n_; }  // no lock held: -Wthread-safety must flag it
 private:
  absl::Mutex mu_;
  int n_ ABSL_GUARDED_BY(mu_) = 0;
};
int main() { Counter c; c.Bump(); }
"""


def clang_command(entry, source):
    """The build's command for `entry`, as a clang syntax check of `source`."""
    args = shlex.split(entry["command"]) if "command" in entry else list(entry["arguments"])
    out, skip = ["clang++"], False
    for a in args[1:]:
        if skip:
            skip = False
        elif a == "-o":
            skip = True
        elif a in ("-c", entry["file"]):
            continue
        else:
            out.append(a)
    return out + FLAGS + [source]


def main():
    db_path, src = sys.argv[1], os.path.realpath(sys.argv[2])
    if shutil.which("clang++") is None:
        print("SKIPPED: no clang++ (tools/setup.sh installs clang)")
        return 0
    db = json.load(open(db_path))
    by_file = {os.path.realpath(e["file"]): e for e in db}
    annotated_headers = set()
    for root, _, names in os.walk(src):
        if "/build" in root[len(src):] or "/." in root[len(src):]:
            continue
        for n in names:
            p = os.path.join(root, n)
            if n.endswith(".h") and ANNOTATION.search(open(p, errors="replace").read()):
                annotated_headers.add(os.path.relpath(p, src))
    units = []
    for path, entry in sorted(by_file.items()):
        if not path.startswith(src + "/") or not path.endswith(".cc"):
            continue
        text = open(path, errors="replace").read()
        includes = set(re.findall(r'#include "([^"]+)"', text))
        if ANNOTATION.search(text) or includes & annotated_headers:
            units.append((path, entry))
    if not units:
        print("FAIL: no translation unit uses the annotations; is compile_commands.json current?")
        return 1
    failed = 0
    for path, entry in units:
        r = subprocess.run(clang_command(entry, path), cwd=entry["directory"],
                           capture_output=True, text=True)
        bad = [l for l in r.stderr.splitlines() if "thread-safety" in l or " error:" in l]
        if r.returncode != 0:
            failed += 1
            print(f"FAIL: {os.path.relpath(path, src)}")
            print("\n".join(bad[:20] or r.stderr.splitlines()[:20]))
    # The probe: the same flags (those of the first unit) on a deliberate violation.
    with tempfile.TemporaryDirectory() as tmp:
        probe = os.path.join(tmp, "probe.cc")
        open(probe, "w").write(PROBE)
        r = subprocess.run(clang_command(units[0][1], probe), cwd=units[0][1]["directory"],
                           capture_output=True, text=True)
        if r.returncode == 0 or "thread-safety" not in r.stderr:
            print("FAIL: a deliberate unguarded access was not flagged:\n" + r.stderr[-2000:])
            return 1
    if failed:
        print(f"FAIL: {failed} of {len(units)} translation units have thread-safety errors")
        return 1
    print(f"thread-safety: {len(units)} translation units clean under clang -Wthread-safety "
          f"({len(annotated_headers)} annotated headers); the probe was flagged")
    return 0


if __name__ == "__main__":
    sys.exit(main())
