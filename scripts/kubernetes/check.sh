#!/usr/bin/env bash
# Checks the Indexed Job manifest offline against Kubernetes' own Job schema, strictly (unknown fields refused), for
# the oldest release whose Indexed Jobs have everything it uses (backoffLimitPerIndex and podFailurePolicy's
# FailIndex are GA in 1.33) and the newest the package knows. No cluster is needed. The schema package is ~110 MB,
# so it lives in a venv of its own (not the .venv the tests use).
set -euo pipefail
cd "$(dirname "$0")/../.."
venv=${PRAXIS_K8S_VENV:-/tmp/praxis-k8s-venv}
[ -x "$venv/bin/kubernetes-validate" ] || {
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet --disable-pip-version-check kubernetes-validate==1.37.0 # schemas up to 1.37
}
for version in 1.33.0 1.37.0; do
    "$venv/bin/kubernetes-validate" --strict -k "$version" scripts/kubernetes/indexed-job.yaml
done
