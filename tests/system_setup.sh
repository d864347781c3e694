#!/usr/bin/env bash
# System packages the test suite needs beyond the Python virtual environment.
# Idempotent: installs only what is missing: Debian's chromium (tests/hint_eval/test_html_chromium.py and the
# board page test) and postgresql (the board tests start their own PostgreSQL server from it).
set -euo pipefail

need=()
[ -x /usr/bin/chromium ] || need+=(chromium fonts-dejavu-core)
compgen -G "/usr/lib/postgresql/*/bin/initdb" >/dev/null || need+=(postgresql)

if [ ${#need[@]} -eq 0 ]; then
    echo "chromium already installed: $(/usr/bin/chromium --version 2>/dev/null || echo /usr/bin/chromium)"
    echo "postgresql already installed: $(ls -d /usr/lib/postgresql/*/bin | head -1)"
    exit 0
fi

if ! command -v apt-get >/dev/null 2>&1; then
    echo "tests/system_setup.sh: apt-get not found; install ${need[*]} (so that /usr/bin/chromium and /usr/lib/postgresql/*/bin/initdb exist)" >&2
    exit 1
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1; then
        SUDO="sudo"
    else
        echo "tests/system_setup.sh: run as root (or install sudo) to apt-get install ${need[*]}" >&2
        exit 1
    fi
fi

export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q "${need[@]}"
[ -x /usr/bin/chromium ] && /usr/bin/chromium --version
ls -d /usr/lib/postgresql/*/bin
