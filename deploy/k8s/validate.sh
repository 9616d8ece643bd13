#!/usr/bin/env bash
# The Kubernetes part of deploy/validate.sh: yamllint and kubernetes-models schemas.
exec "$(dirname "$0")/../validate.sh" k8s "$@"
