"""The package's gRPC stubs come from proto/ when it is built (pyproject.toml has
the rest). A tree that stage_package.py laid out has them already; a build from
client/python itself generates them from ../../proto (or $R3PM_PROTO_DIR) with
Debian's grpc_tools, so `pip install --no-deps --no-build-isolation client/python`
works from a checkout."""

import os
import sys

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = os.path.dirname(os.path.abspath(__file__))
STUBS = ("registration_pb2.py", "registration_pb2_grpc.py")


class BuildPyWithStubs(build_py):
    def run(self) -> None:
        super().run()
        if all(os.path.isfile(os.path.join(HERE, "r3pm_client", "_proto", name)) for name in STUBS):
            return  # staged: build_py copied them with the package
        sys.path.insert(0, HERE)
        from stage_package import default_proto_dir, generate_stubs

        proto_dir = os.environ.get("R3PM_PROTO_DIR") or default_proto_dir()
        try:
            generate_stubs(proto_dir, os.path.join(self.build_lib, "r3pm_client", "_proto"))
        except RuntimeError as error:
            sys.exit(f"r3pm_client: cannot generate the gRPC stubs: {error}")


setup(cmdclass={"build_py": BuildPyWithStubs})
