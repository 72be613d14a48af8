#!/usr/bin/env bash
# Debian 13's Blender 4.3 leg (scripts/ci/test-debian.sh trixie), under its old name.
exec bash "$(dirname "$0")/test-debian.sh" trixie "$@"
