#!/usr/bin/env python3
"""The Python client backs off as an overloaded server asks: a RESOURCE_EXHAUSTED
answer with a grpc-retry-pushback-ms trailer is sent again after that pause; any
other failure, or one without the trailer, reaches the caller at once. Points
are checked before anything is sent (ValueError naming the problem), numpy
arrays and sequences travel as the same bytes, a result's transform reads as a
4x4 array. No server: the stub is a fake.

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
    """Answers Register with the queued errors, then with "ok"."""

    def __init__(self, errors):
        self.errors, self.calls = list(errors), []

    def Register(self, chunks, timeout=None, metadata=None):
        self.calls.append((list(chunks), time.monotonic()))
        if self.errors:
            raise self.errors.pop(0)
        return "ok"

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
        self.assertFalse(parse(["info"]).json)


if __name__ == "__main__":
    unittest.main()
