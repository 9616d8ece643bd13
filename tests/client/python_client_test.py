#!/usr/bin/env python3
"""The Python client backs off as an overloaded server asks: a RESOURCE_EXHAUSTED
answer with a grpc-retry-pushback-ms trailer is sent again after that pause (for
register and identify alike); any other failure, or one without the trailer,
reaches the caller at once. Points are checked before anything is sent
(ValueError naming the problem), numpy arrays and sequences travel as the same
bytes, a result's transform reads as a 4x4 array, an inspection and an
identification as the CLI's JSON dicts. No server: the stub is a fake.

   python_client_test.py STUB_DIR CLIENT_DIR"""

import sys
import time
import unittest

sys.path[:0] = sys.argv[1:3]
del sys.argv[1:3]
import grpc  # noqa: E402
import numpy as np  # noqa: E402
import r3pm_client  # noqa: E402
import r3pm_client.cli  # noqa: E402


class FakeError(grpc.RpcError):
    def __init__(self, code, trailers=()):
        super().__init__()
        self._code, self._trailers = code, trailers

    def code(self):
        return self._code

    def trailing_metadata(self):
        return self._trailers


class FakeStub:
    """Answers Register and IdentifyPart with the queued errors, then with "ok"."""

    def __init__(self, errors):
        self.errors, self.calls = list(errors), []

    def Register(self, chunks, timeout=None, metadata=None):
        self.calls.append((list(chunks), time.monotonic()))
        if self.errors:
            raise self.errors.pop(0)
        return "ok"

    IdentifyPart = Register

    def RegisterStream(self, chunks, timeout=None, metadata=None):
        """Reads the whole stream (as gRPC's thread would), one result per scan."""
        chunks = list(chunks)
        self.calls.append((chunks, time.monotonic()))
        pb = r3pm_client.pb
        return iter([pb.RegistrationResult(cad_id=c.header.cad_id, scan_index=i)
                     for i, c in enumerate(c for c in chunks if c.HasField("header"))])


def client_with(stub):
    client = r3pm_client.Client("127.0.0.1:1")
    client._stub = stub
    return client


POINTS = [(0.0, 0.0, 0.0)] * 30
OVERLOADED = FakeError(grpc.StatusCode.RESOURCE_EXHAUSTED, (("grpc-retry-pushback-ms", "80"),))


class Verdict(unittest.TestCase):
    def test_names_the_status_as_the_cli_does(self):
        pb = r3pm_client.pb
        result = pb.RegistrationResult(verdict=pb.Verdict(status=pb.VERDICT_STATUS_AMBIGUOUS, score=0.9,
                                                          margin=0.01))
        self.assertEqual(r3pm_client.verdict(result), {"status": "ambiguous", "score": 0.9, "margin": 0.01})
        self.assertEqual(r3pm_client.verdict(pb.RegistrationResult())["status"], "unknown")


class Pushback(unittest.TestCase):
    def test_reads_the_trailer(self):
        self.assertEqual(r3pm_client.retry_pushback_s(OVERLOADED), 0.08)
        self.assertIsNone(r3pm_client.retry_pushback_s(FakeError(grpc.StatusCode.RESOURCE_EXHAUSTED)))
        self.assertIsNone(r3pm_client.retry_pushback_s(
            FakeError(grpc.StatusCode.RESOURCE_EXHAUSTED, (("grpc-retry-pushback-ms", "-5"),))))
        self.assertIsNone(r3pm_client.retry_pushback_s(
            FakeError(grpc.StatusCode.UNAVAILABLE, (("grpc-retry-pushback-ms", "80"),))))

    def test_an_overloaded_answer_is_retried_after_the_pause(self):
        stub = FakeStub([OVERLOADED, OVERLOADED])
        self.assertEqual(client_with(stub).register("bracket", POINTS), "ok")
        self.assertEqual(len(stub.calls), 3)
        self.assertGreaterEqual(stub.calls[1][1] - stub.calls[0][1], 0.08)
        self.assertEqual(stub.calls[0][0], stub.calls[2][0])  # the same scan each time

    def test_gives_up_after_its_retries_and_at_once_on_other_errors(self):
        stub = FakeStub([OVERLOADED] * 5)
        with self.assertRaises(grpc.RpcError):
            client_with(stub).register("bracket", POINTS, overload_retries=2)
        self.assertEqual(len(stub.calls), 3)
        stub = FakeStub([FakeError(grpc.StatusCode.NOT_FOUND), OVERLOADED])
        with self.assertRaises(grpc.RpcError):
            client_with(stub).register("bracket", POINTS)
        self.assertEqual(len(stub.calls), 1)


def sent_points(chunks):
    return np.frombuffer(b"".join(c.points_xyz for c in chunks), dtype="<f4").reshape(-1, 3)


class Points(unittest.TestCase):
    XYZ = [(1.0, 2.0, 3.0), (4.5, -5.0, 6.25), (0.0, 0.0, 1e-3)]

    def test_arrays_and_sequences_travel_as_the_same_float32_triples(self):
        sent = []
        for points in (self.XYZ, np.array(self.XYZ), np.array(self.XYZ, dtype=np.float32),
                       np.array(self.XYZ, dtype=">f8"), np.asfortranarray(self.XYZ), (p for p in self.XYZ)):
            stub = FakeStub([])
            client_with(stub).register("bracket", points)
            chunks = stub.calls[0][0]
            self.assertEqual(chunks[0].header.expected_points, 3)
            self.assertTrue(chunks[-1].end_of_scan)
            sent.append(b"".join(c.points_xyz for c in chunks))
        self.assertEqual(len(set(sent)), 1)
        np.testing.assert_array_equal(np.frombuffer(sent[0], "<f4").reshape(-1, 3),
                                      np.array(self.XYZ, dtype=np.float32))

    def test_chunks_split_at_the_chunk_size(self):
        points = np.arange(30, dtype=np.float64).reshape(10, 3)
        chunks = list(r3pm_client.scan_chunks(r3pm_client.pb.ScanHeader(cad_id="x"), points, chunk_points=4))
        self.assertEqual([len(c.points_xyz) // 12 for c in chunks], [4, 4, 2])
        self.assertEqual([c.end_of_scan for c in chunks], [False, False, True])
        self.assertEqual([c.HasField("header") for c in chunks], [True, False, False])
        np.testing.assert_array_equal(sent_points(chunks), points)

    def test_bad_points_are_refused_before_anything_is_sent(self):
        nan = np.array(self.XYZ)
        nan[1, 2] = np.nan
        cases = {
            "empty": ([], "empty"), "empty array": (np.zeros((0, 3)), "empty"),
            "one point flat": (np.ones(3), "shape (N, 3); got (3,)"),
            "transposed": (np.ones((3, 5)), "transposed"),
            "with normals": (np.ones((5, 6)), "points[:, :3]"),
            "ragged": ([(1, 2, 3), (1, 2)], "(x, y, z) triples"),
            "NaN": (nan, "1 of 3 points have a coordinate not finite (NaN or infinity), the first at index 1"),
            "infinity": ([(0, 0, float("inf"))], "not finite"),
            "beyond float32": (np.array([[1e39, 0, 0]]), "beyond float32's range"),
            "complex": (np.ones((2, 3), dtype=complex), "real numbers"),
            "strings": ([("a", "b", "c")], "real numbers"),
            "not points": (5, "not int"),
        }
        for name, (points, message) in cases.items():
            with self.subTest(name):
                stub = FakeStub([])
                with self.assertRaises(ValueError) as raised:
                    client_with(stub).register("bracket", points)
                self.assertIn(message, str(raised.exception))
                self.assertEqual(stub.calls, [])

    def test_a_refused_scan_ends_the_stream_after_the_results_before_it(self):
        stub = FakeStub([])
        good = np.ones((5, 3))
        results = client_with(stub).register_stream([("a", good), ("b", good), ("c", np.ones((5, 2))),
                                                     ("d", good)])
        self.assertEqual([next(results).cad_id, next(results).cad_id], ["a", "b"])
        with self.assertRaises(ValueError) as raised:
            next(results)
        self.assertIn("scan 2 ('c')", str(raised.exception))
        self.assertEqual(sum(c.HasField("header") for c in stub.calls[0][0]), 2)  # d never sent

    def test_a_stream_of_good_scans_ends_normally(self):
        stub = FakeStub([])
        results = list(client_with(stub).register_stream([("a", np.ones((5, 3)))] * 3))
        self.assertEqual([r.scan_index for r in results], [0, 1, 2])


class Identify(unittest.TestCase):
    def test_sends_the_candidates_and_options_without_a_cad_id(self):
        stub = FakeStub([])
        client_with(stub).identify(POINTS, candidates=("flange", "shaft"), request_id="id-1",
                                   shortlist=2, budget_ms=250.0, seed=4)
        chunks = stub.calls[0][0]
        header = chunks[0].header
        self.assertEqual(header.cad_id, "")
        self.assertEqual(list(header.candidate_cad_ids), ["flange", "shaft"])
        self.assertEqual((header.identification.shortlist, header.identification.budget_ms), (2, 250.0))
        self.assertEqual((header.request_id, header.options.seed, header.expected_points), ("id-1", 4, 30))
        self.assertTrue(chunks[-1].end_of_scan)

    def test_an_overloaded_answer_is_retried_as_for_register(self):
        stub = FakeStub([OVERLOADED])
        self.assertEqual(client_with(stub).identify(POINTS), "ok")
        self.assertEqual(len(stub.calls), 2)
        self.assertGreaterEqual(stub.calls[1][1] - stub.calls[0][1], 0.08)
        self.assertEqual(stub.calls[0][0], stub.calls[1][0])
        stub = FakeStub([OVERLOADED] * 3)
        with self.assertRaises(grpc.RpcError):
            client_with(stub).identify(POINTS, overload_retries=1)
        self.assertEqual(len(stub.calls), 2)
        stub = FakeStub([FakeError(grpc.StatusCode.NOT_FOUND)])
        with self.assertRaises(grpc.RpcError):
            client_with(stub).identify(POINTS)
        self.assertEqual(len(stub.calls), 1)

    def test_one_string_of_candidates_and_bad_points_are_refused_before_sending(self):
        stub = FakeStub([])
        with self.assertRaises(ValueError) as raised:
            client_with(stub).identify(POINTS, candidates="flange")
        self.assertIn("['flange']", str(raised.exception))
        with self.assertRaises(ValueError):
            client_with(stub).identify(np.ones((4, 2)))
        self.assertEqual(stub.calls, [])

    def test_reads_as_the_cli_json(self):
        pb = r3pm_client.pb
        values = [1, 0, 0, 10, 0, 1, 0, 20, 0, 0, 1, 30, 0, 0, 0, 1]
        result = pb.IdentificationResult(
            cad_id="angle_bracket", prune_ms=1.5, register_ms=20.0, total_ms=22.0,
            candidates=[pb.IdentificationCandidate(cad_id="angle_bracket", stage=pb.CANDIDATE_STAGE_REGISTERED,
                                                   shape_distance=0.1, score=0.93,
                                                   verdict=pb.VERDICT_STATUS_ALIGNED,
                                                   transform=pb.Transform(matrix=values), fitness=0.8),
                        pb.IdentificationCandidate(cad_id="shaft", stage=pb.CANDIDATE_STAGE_FAILED,
                                                   shape_distance=0.4, failure="too few points"),
                        pb.IdentificationCandidate(cad_id="base_plate",
                                                   stage=pb.CANDIDATE_STAGE_PRUNED_BY_SIZE,
                                                   shape_distance=float("inf"))])
        found = r3pm_client.identification(result)
        self.assertEqual(found["cad_id"], "angle_bracket")
        self.assertEqual(found["times_ms"], {"prune": 1.5, "register": 20.0, "total": 22.0})
        first, failed, pruned = found["candidates"]
        self.assertEqual((first["stage"], first["verdict"], first["score"], first["fitness"]),
                         ("registered", "aligned", 0.93, 0.8))
        self.assertEqual(first["transform"][1], [0, 1, 0, 20])
        self.assertEqual((failed["stage"], failed["failure"], failed["transform"], failed["score"]),
                         ("failed", "too few points", None, None))
        self.assertEqual((pruned["stage"], pruned["shape_distance"]), ("pruned-by-size", None))
        self.assertNotIn("failure", pruned)
        self.assertIsNone(r3pm_client.identification(pb.IdentificationResult())["cad_id"])


class Inspection(unittest.TestCase):
    def result(self, **fields):
        pb = r3pm_client.pb
        inspection = pb.Inspection(
            reference=pb.INSPECTION_REFERENCE_MESH, inspected_points=90, unrelated_points=10,
            max_deviation=3.0, deviation_mean=0.01, deviation_std=0.2, deviation_min=-0.5,
            deviation_max=0.6, deviation_p50=0.0, deviation_p90=0.25, deviation_p95=0.3,
            deviation_p99=0.5, tolerance=0.3, out_of_tolerance_points=4, coverage=0.4,
            coverage_radius=1.2,
            bands=[pb.ToleranceBand(limit=0.1, points=45, share=0.5),
                   pb.ToleranceBand(limit=0.3, points=86, share=86 / 90)], **fields)
        return pb.RegistrationResult(inspection=inspection)

    def test_reads_as_the_cli_json(self):
        found = r3pm_client.inspection(self.result())
        self.assertEqual(found["reference"], "mesh")
        self.assertEqual((found["inspected_points"], found["unrelated_points"]), (90, 10))
        self.assertEqual(found["deviation"], {"mean": 0.01, "std": 0.2, "min": -0.5, "max": 0.6, "p50": 0.0,
                                              "p90": 0.25, "p95": 0.3, "p99": 0.5})
        self.assertEqual(found["bands"][0], {"limit": 0.1, "points": 45, "share": 0.5})
        self.assertEqual((found["tolerance"], found["out_of_tolerance_points"]), (0.3, 4))
        self.assertEqual((found["coverage"], found["coverage_radius"], found["max_deviation"]),
                         (0.4, 1.2, 3.0))
        self.assertEqual(r3pm_client.inspection(self.result().inspection), found)  # the message itself too

    def test_deviations_are_the_packed_float32_values(self):
        values = np.array([0.5, -0.25, np.nan, 1e-3], dtype="<f4")
        got = r3pm_client.deviations(self.result(deviations_f32=values.tobytes()))
        self.assertEqual(got.dtype, np.float32)
        np.testing.assert_array_equal(got, values)
        got[0] = 7  # a copy the caller may change

    def test_absent_is_a_value_error_saying_what_to_ask_for(self):
        pb = r3pm_client.pb
        for read in (r3pm_client.inspection, r3pm_client.deviations):
            with self.assertRaises(ValueError) as raised:
                read(pb.RegistrationResult())
            self.assertIn("InspectionOptions", str(raised.exception))
        with self.assertRaises(ValueError) as raised:
            r3pm_client.deviations(self.result())
        self.assertIn("return_deviations=True", str(raised.exception))
        with self.assertRaises(ValueError):
            r3pm_client.deviations(self.result(deviations_f32=b"abcde"))

    def test_register_passes_the_options_through(self):
        stub = FakeStub([])
        pb = r3pm_client.pb
        client_with(stub).register("bracket", POINTS,
                                   inspection=pb.InspectionOptions(bands=[0.2, 0.5], return_deviations=True))
        header = stub.calls[0][0][0].header
        self.assertTrue(header.options.HasField("inspection"))
        self.assertEqual(list(header.options.inspection.bands), [0.2, 0.5])
        self.assertTrue(header.options.inspection.return_deviations)
        client_with(stub).register("bracket", POINTS)
        self.assertFalse(stub.calls[1][0][0].header.options.HasField("inspection"))


class TransformMatrix(unittest.TestCase):
    def test_is_the_row_major_4x4_of_a_result_an_alternative_or_a_transform(self):
        pb = r3pm_client.pb
        values = [1, 0, 0, 10, 0, 0, -1, 20, 0, 1, 0, 30, 0, 0, 0, 1]
        result = pb.RegistrationResult(transform=pb.Transform(matrix=values),
                                       runner_up=pb.Alternative(transform=pb.Transform(matrix=values)))
        for message in (result, result.runner_up, result.transform):
            matrix = r3pm_client.transform_matrix(message)
            self.assertEqual((matrix.shape, matrix.dtype), ((4, 4), np.float64))
            np.testing.assert_array_equal(matrix[:3, 3], [10, 20, 30])
            np.testing.assert_array_equal(matrix @ [0, 1, 0, 1], [10, 20, 31, 1])

    def test_a_failed_scan_has_none(self):
        pb = r3pm_client.pb
        failed = pb.RegistrationResult(failure=pb.ScanFailure(code=5, code_name="NOT_FOUND",
                                                              message="unknown cad_id 'x'"))
        with self.assertRaises(ValueError) as raised:
            r3pm_client.transform_matrix(failed)
        self.assertIn("NOT_FOUND: unknown cad_id 'x'", str(raised.exception))


class CommandLine(unittest.TestCase):
    def test_json_goes_before_or_after_the_command(self):
        parse = r3pm_client.cli._parser().parse_args
        self.assertTrue(parse(["--json", "list"]).json)
        self.assertTrue(parse(["list", "--json"]).json)
        self.assertTrue(parse(["register", "--cad", "x", "scan.ply", "--json"]).json)
        self.assertTrue(parse(["identify", "scan.ply", "--json"]).json)
        self.assertFalse(parse(["info"]).json)

    def test_identify_and_inspect_arguments(self):
        parse = r3pm_client.cli._parser().parse_args
        args = parse(["identify", "--candidates", "flange,shaft", "--shortlist", "2", "scan.ply"])
        self.assertEqual((args.candidates, args.shortlist, args.scan), ("flange,shaft", 2, "scan.ply"))
        self.assertEqual(r3pm_client.cli._split_ids(args.candidates), ["flange", "shaft"])
        self.assertEqual(r3pm_client.cli._split_ids(""), [])
        self.assertEqual(r3pm_client.cli._split_ids("a,"), ["a", ""])  # refused by the server, not "a"
        self.assertTrue(parse(["register", "--cad", "x", "--inspect", "scan.ply"]).inspect)
        self.assertFalse(parse(["register", "--cad", "x", "scan.ply"]).inspect)

    def test_json_has_no_nan(self):
        self.assertEqual(r3pm_client.cli._dumps({"a": [float("nan"), 1.0], "b": float("inf")}),
                         '{"a": [null, 1.0], "b": null}')


if __name__ == "__main__":
    unittest.main()
