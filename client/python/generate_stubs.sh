#!/bin/sh
# Generates the Python stubs of proto/r3pm/v1 into OUT_DIR (default: this folder,
# where .gitignore keeps them out of the repository). Uses Debian's grpc tools.
set -eu
here=$(cd "$(dirname "$0")" && pwd)
out=${1:-$here}
mkdir -p "$out"
/usr/bin/python3 -m grpc_tools.protoc -I "$here/../../proto" \
  --python_out="$out" --grpc_python_out="$out" r3pm/v1/registration.proto
