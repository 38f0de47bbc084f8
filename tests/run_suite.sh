#!/usr/bin/env bash
# The whole test suite on a fresh machine (Python 3.11, pip, apt): installs what the tests need
# (the package with its test extras, Debian's chromium for the browser tests), lints, then runs
# pytest. Extra arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v chromium >/dev/null 2>&1 && [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
fi
python3 -m pip install -q --disable-pip-version-check -e ".[test]"
ruff check .
ruff format --check .
python3 -m pytest "$@"
