#!/usr/bin/python3
"""The Python client as a user gets it: laid out by client/python/stage_package.py
(stubs generated inside the package), installed with
`pip install --no-deps --no-build-isolation` into a fresh venv over Debian's
grpcio, protobuf and numpy, and used from that venv's python, outside the source
tree, against a real r3pm-server: list_cad_models, a registration read as numpy
(a 4x4 transform near the sample's ground truth, fitness, verdict), the same scan
as float32 and float64 arrays, an inspection and an identification read through
the package's helpers, register_stream, the command line, an unknown cad_id
(NOT_FOUND naming it) and a NaN point (ValueError before anything is sent).

   python_package_test.py SERVER_BINARY SOURCE_DIR SCRATCH_DIR

Exits 77 (skipped) when /usr/bin/python3 lacks venv/ensurepip, pip, setuptools,
wheel or grpc_tools."""

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import textwrap

SKIP = 77
SYSTEM_PYTHON = "/usr/bin/python3"
NEEDED = {"ensurepip": "python3-venv", "venv": "python3-venv", "pip": "python3-pip",
          "setuptools": "python3-setuptools", "wheel": "python3-wheel",
          "grpc_tools.protoc": "python3-grpc-tools", "grpc": "python3-grpcio",
          "google.protobuf": "python3-protobuf", "numpy": "python3-numpy"}

# Runs in the venv, from a folder outside the source tree: argv = address, source dir.
CHECK = textwrap.dedent('''
    import math, os, sys, time
    import grpc
    import numpy as np
    import r3pm_client

    address, source = sys.argv[1], os.path.realpath(sys.argv[2])
    package = os.path.dirname(os.path.realpath(r3pm_client.__file__))
    assert package.startswith(os.path.join(os.path.realpath(sys.prefix), "lib")), (package, sys.prefix)
    assert package != os.path.join(source, "client", "python", "r3pm_client"), "imported from the sources"
    assert r3pm_client._pb.SOURCE == "r3pm_client._proto", r3pm_client._pb.SOURCE
    assert r3pm_client.pb.__name__ == "r3pm_client._proto.registration_pb2", r3pm_client.pb.__name__
    assert not any(name == "r3pm" or name.startswith("r3pm.") for name in sys.modules), \\
        "a top-level r3pm package was imported"
    assert os.path.isfile(os.path.join(package, "py.typed")), "py.typed is not installed"

    client = r3pm_client.Client(address, timeout=120)
    deadline = time.monotonic() + 120
    while True:  # the server answers UNAVAILABLE while it loads
        try:
            info = client.server_info()
            break
        except grpc.RpcError as error:
            if error.code() != grpc.StatusCode.UNAVAILABLE or time.monotonic() > deadline:
                raise
            time.sleep(0.2)
    print(f"server {info.build.version}, model {info.model_version}")

    models = [m.cad_id for m in client.list_cad_models().models]
    assert "angle_bracket" in models, models

    scan = os.path.join(source, "models", "samples", "angle_bracket_scan.ply")
    points = np.asarray(r3pm_client.read_points(scan), dtype=np.float32)
    assert points.ndim == 2 and points.shape[1] == 3 and len(points) > 1000, points.shape
    result = client.register("angle_bracket", points, seed=5)
    assert isinstance(result, r3pm_client.pb.RegistrationResult), type(result)
    T = r3pm_client.transform_matrix(result)
    assert isinstance(T, np.ndarray) and T.shape == (4, 4) and T.dtype == np.float64, (type(T), T)
    assert np.isfinite(T).all() and np.allclose(T[3], [0, 0, 0, 1]), T
    assert abs(np.linalg.det(T[:3, :3]) - 1) < 1e-6, T
    assert np.allclose(T.ravel(), list(result.transform.matrix)), "not row-major"
    truth = np.loadtxt(os.path.join(source, "models", "samples", "angle_bracket_scan.pose.txt"))
    cos = (np.trace(T[:3, :3].T @ truth[:3, :3]) - 1) / 2
    rotation_error = math.degrees(math.acos(max(-1.0, min(1.0, cos))))
    assert rotation_error < 5, (rotation_error, T, truth)
    assert result.fitness > 0.5, result.fitness
    verdict = r3pm_client.verdict(result)
    assert result.HasField("verdict") and verdict["status"] in ("aligned", "ambiguous", "rejected"), verdict
    assert result.points_received == len(points) and result.non_finite_dropped == 0, result
    print(f"registered {len(points)} points: fitness {result.fitness:.3f}, rotation error "
          f"{rotation_error:.2f} deg, verdict {verdict['status']} ({verdict['score']:.3f})")

    # float64 and a list of tuples travel as the same float32 bytes: the same result.
    for same in (points.astype(np.float64), [tuple(p) for p in points.tolist()]):
        again = r3pm_client.transform_matrix(client.register("angle_bracket", same, seed=5))
        assert np.array_equal(again, T), (again, T)

    try:
        client.register("no_such_part", points)
        raise AssertionError("an unknown cad_id registered")
    except grpc.RpcError as error:
        assert error.code() == grpc.StatusCode.NOT_FOUND, error.code()
        assert "no_such_part" in error.details(), error.details()

    # Inspection and identification: the new calls and helpers of the installed package.
    inspected = client.register("angle_bracket", points, seed=5,
                                inspection=r3pm_client.pb.InspectionOptions(return_deviations=True))
    report = r3pm_client.inspection(inspected)
    assert report["reference"] == "mesh" and len(report["bands"]) == 3, report
    assert report["inspected_points"] + report["unrelated_points"] == len(points), report
    assert 0 < report["coverage"] <= 1, report
    deviations = r3pm_client.deviations(inspected)
    assert deviations.dtype == np.float32 and deviations.shape == (len(points),), deviations.shape
    # The inspection fits the pose to the CAD surface: it moves, by little, towards the truth.
    fitted = r3pm_client.transform_matrix(inspected)
    assert np.abs(fitted[:3, 3] - T[:3, 3]).max() < 1.0, (fitted, T)
    assert np.abs(fitted[:3, 3] - truth[:3, 3]).max() <= np.abs(T[:3, 3] - truth[:3, 3]).max() + 0.01, \
        (fitted, T, truth)
    found = client.identify(points, candidates=["angle_bracket", "flange"], seed=5, budget_ms=60000)
    summary = r3pm_client.identification(found)
    assert sorted(c["cad_id"] for c in summary["candidates"]) == ["angle_bracket", "flange"], summary
    assert summary["cad_id"] in ("angle_bracket", None), summary
    assert set(summary["times_ms"]) == {"prune", "register", "total"}, summary
    print(f"inspected: mean deviation {report['deviation']['mean']:.3f}, coverage "
          f"{report['coverage']:.2f}; identified: {summary['cad_id']}")

    bad = points.copy()
    bad[7, 1] = np.nan
    try:
        client.register("angle_bracket", bad)
        raise AssertionError("a NaN point was sent")
    except ValueError as error:
        assert "not finite" in str(error) and "index 7" in str(error), error

    # A stream: one result per scan in order; the server's failure in its result;
    # a scan the client refuses ends the stream after the results before it.
    stream = client.register_stream([("angle_bracket", points), ("no_such_part", points[:100]),
                                     ("angle_bracket", bad)])
    first = next(stream)
    assert first.scan_index == 0 and first.fitness > 0.5, first
    second = next(stream)
    assert second.failure.code_name == "NOT_FOUND" and "no_such_part" in second.failure.message, second
    try:
        next(stream)
        raise AssertionError("the stream sent a NaN point")
    except ValueError as error:
        assert "scan 2" in str(error) and "not finite" in str(error), error
    client.close()
    print("ok")
''')


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def run(command, what, **kwargs):
    out = subprocess.run(command, capture_output=True, text=True, check=False, **kwargs)
    if out.returncode != 0:
        print(f"FAIL: {what} (exit {out.returncode}): {' '.join(command)}\n{out.stdout}{out.stderr}")
        sys.exit(1)
    return out


def clean_env():
    """The environment without what would point python, pip or the server elsewhere."""
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("PYTHON", "PIP_", "R3PM_", "VIRTUAL_ENV"))}
    env["PIP_CONFIG_FILE"] = os.devnull
    env["PIP_DISABLE_PIP_VERSION_CHECK"] = "1"
    return env


def main():
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    server_bin, source, scratch = (os.path.abspath(a) for a in sys.argv[1:4])
    if not os.access(server_bin, os.X_OK):
        print(f"FAIL: {server_bin} is not an executable")
        return 1
    if not os.path.exists(SYSTEM_PYTHON):
        print(f"SKIP: {SYSTEM_PYTHON} not found")
        return SKIP
    probe = ("import importlib.util, sys\n"
             f"missing = [m for m in {sorted(NEEDED)!r} if importlib.util.find_spec(m) is None]\n"
             "print(' '.join(missing))")
    missing = subprocess.run([SYSTEM_PYTHON, "-I", "-c", probe], capture_output=True, text=True,
                             env=clean_env()).stdout.split()
    if missing:
        print(f"SKIP: {SYSTEM_PYTHON} lacks {', '.join(missing)} "
              f"(Debian: {' '.join(sorted({NEEDED[m] for m in missing}))})")
        return SKIP
    env = clean_env()

    package, venv = os.path.join(scratch, "package"), os.path.join(scratch, "venv")
    shutil.rmtree(venv, ignore_errors=True)
    run([SYSTEM_PYTHON, os.path.join(source, "client", "python", "stage_package.py"), package],
        "staging the package", env=env)
    venv_out = subprocess.run([SYSTEM_PYTHON, "-m", "venv", "--system-site-packages", venv],
                              capture_output=True, text=True, env=env)
    if venv_out.returncode != 0:
        print(f"SKIP: cannot make a venv: {venv_out.stdout}{venv_out.stderr}")
        return SKIP
    python = os.path.join(venv, "bin", "python")
    run([python, "-m", "pip", "install", "--no-deps", "--no-build-isolation", "--no-index", package],
        "pip install", env=env)

    address = f"127.0.0.1:{free_port()}"
    log_path = os.path.join(scratch, "server.log")
    with open(log_path, "w") as log:
        server = subprocess.Popen(
            [server_bin, "--address", address, "--metrics-address", "off",
             "--cad-dir", os.path.join(source, "models", "cad"),
             "--model", os.path.join(source, "models", "r3pm-default.r3w"),
             "--hypothesis-budget-ms", "60000"],  # no machine runs out of it: results as on any CPU
            stdout=log, stderr=subprocess.STDOUT, env=env)
    work = tempfile.mkdtemp(prefix="r3pm-pypkg-")  # outside the sources: not on sys.path
    try:
        check = os.path.join(work, "check_installed.py")
        with open(check, "w") as f:
            f.write(CHECK)
        out = subprocess.run([python, "-I", check, address, source], cwd=work, env=env,
                             capture_output=True, text=True, timeout=400)
        print(out.stdout, end="")
        if out.returncode != 0 or not out.stdout.rstrip().endswith("ok"):
            with open(log_path) as f:
                server_log = f.read()[-4000:]
            print(f"FAIL: the installed client (exit {out.returncode}):\n{out.stderr}\n"
                  f"server log (end):\n{server_log}")
            return 1
        cli = run([python, "-I", "-m", "r3pm_client", "--server", address, "list", "--json"],
                  "python -m r3pm_client list --json", cwd=work, env=env)
        if '"angle_bracket"' not in cli.stdout:
            print(f"FAIL: python -m r3pm_client list --json lacks angle_bracket:\n{cli.stdout}")
            return 1
        cli = subprocess.run([python, "-I", "-m", "r3pm_client", "--server", address, "register",
                              "--cad", "no_such_part",
                              os.path.join(source, "models", "samples", "angle_bracket_scan.ply")],
                             capture_output=True, text=True, cwd=work, env=env)
        if cli.returncode != 1 or "NOT_FOUND" not in cli.stderr or "no_such_part" not in cli.stderr:
            print(f"FAIL: python -m r3pm_client register --cad no_such_part: exit {cli.returncode}, "
                  f"stderr {cli.stderr!r}")
            return 1
    finally:
        if server.poll() is None:
            server.send_signal(signal.SIGTERM)
            try:
                server.wait(20)
            except subprocess.TimeoutExpired:
                server.kill()
                server.wait()
        shutil.rmtree(work, ignore_errors=True)
    print("PASS: installed into a venv, registered through r3pm-server")
    return 0


if __name__ == "__main__":
    sys.exit(main())
