#!/bin/sh
# Render a study report in headless Chromium and check that its tables and figures show.
# Installs Debian's chromium when it is missing (needs root), then runs the browser test.
set -e
command -v chromium >/dev/null 2>&1 || { apt-get update -q && apt-get install -y -q chromium; }
python -m pytest -q tests/test_study_cli.py -k "report"
