#!/usr/bin/env python3
"""The Python client backs off as an overloaded server asks: a RESOURCE_EXHAUSTED
answer with a grpc-retry-pushback-ms trailer is sent again after that pause; any
other failure, or one without the trailer, reaches the caller at once.

   python_client_test.py STUB_DIR CLIENT_DIR"""

import sys
import time
import unittest

sys.path[:0] = sys.argv[1:3]
del sys.argv[1:3]
import grpc  # noqa: E402
import r3pm_client  # noqa: E402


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


if __name__ == "__main__":
    unittest.main()
