#!/usr/bin/python3
"""check_version.py BIN_DIR VERSION: `inclino-device --version` and `inclino-gateway --version`
each print "NAME VERSION" (VERSION: CMake's PROJECT_VERSION) on one line and exit 0."""
import subprocess
import sys


def main():
    bin_dir, version = sys.argv[1], sys.argv[2]
    failed = False
    for name in ("inclino-device", "inclino-gateway"):
        result = subprocess.run([f"{bin_dir}/{name}", "--version"], capture_output=True, text=True)
        want = f"{name} {version}\n"
        if result.returncode != 0 or result.stdout != want:
            print(f"FAIL: {name} --version: exit {result.returncode}, printed "
                  f"{result.stdout!r}{result.stderr!r}, want {want!r} and exit 0", file=sys.stderr)
            failed = True
        else:
            print(f"{name} --version: {result.stdout.strip()}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
