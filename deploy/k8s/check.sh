#!/usr/bin/env bash
# Validate the manifests (and fill.sh's output) against the Kubernetes OpenAPI
# schemas, offline, with kubernetes-validate (PyPI; it ships the schemas), strict:
# unknown fields are errors too. Checks the schemas only, not a real cluster.
#
#   deploy/k8s/check.sh [KUBERNETES_VERSION...]     (default: 1.29.0 and the newest)
# KUBERNETES_VALIDATE: the kubernetes-validate command (default: on PATH).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
kv=${KUBERNETES_VALIDATE:-kubernetes-validate}
command -v "$kv" >/dev/null 2>&1 || { echo "check.sh: $kv not found: pip install kubernetes-validate" >&2; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$here/fill.sh" 13 2 3 >"$tmp/tiles-13-2-3.yaml"
grep -q 'completions: 7 ' "$tmp/tiles-13-2-3.yaml" || { echo "check.sh: fill.sh did not set completions" >&2; exit 1; }
grep -q 'value: "13"' "$tmp/tiles-13-2-3.yaml" || { echo "check.sh: fill.sh did not set OCTABAKE_TILES" >&2; exit 1; }
versions=("$@")
[ "${#versions[@]}" -gt 0 ] || versions=(1.29.0 latest)
for v in "${versions[@]}"; do
  args=(--strict)
  [ "$v" = latest ] || args+=(-k "$v")
  "$kv" "${args[@]}" "$here"/*.yaml "$tmp/tiles-13-2-3.yaml"
done
