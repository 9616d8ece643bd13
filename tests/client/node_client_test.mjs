// The Node.js client (client/node): input checks and the PLY reader offline, the
// messages it sends and its overload back-off against an in-process fake server,
// and every call against the real r3pm-server. Run by node_client_test.sh, which
// installs the package and starts the servers; environment:
//   R3PM_NODE_CLIENT            the installed package (index.js, node_modules, proto/)
//   R3PM_SOURCE_DIR             the repository (sample scan, ground-truth pose)
//   R3PM_TEST_ADDRESS           a server that wants the bearer token R3PM_TEST_TOKEN
//   R3PM_TEST_OVERLOAD_ADDRESS  a server with one worker and an in-flight limit of 1
//   R3PM_TEST_SERVER_PID, R3PM_TEST_OVERLOAD_SERVER_PID  their processes
import assert from "node:assert/strict";
import { execFile } from "node:child_process";
import fs from "node:fs";
import { createRequire } from "node:module";
import os from "node:os";
import path from "node:path";
import { after, before, describe, test } from "node:test";
import { promisify } from "node:util";

const env = (name) => {
  const value = process.env[name];
  if (!value) throw new Error(`${name} is not set (run tests/client/node_client_test.sh)`);
  return value;
};
const clientDir = env("R3PM_NODE_CLIENT");
const sourceDir = env("R3PM_SOURCE_DIR");
const require = createRequire(path.join(clientDir, "index.js"));
const r3pm = require("./index.js");
const grpc = require("@grpc/grpc-js");
const protoLoader = require("@grpc/proto-loader");
const { Client, verdict, readPoints, scanChunks, toFloat32, CHUNK_POINTS, status } = r3pm;

const samplePath = path.join(sourceDir, "models", "samples", "angle_bracket_scan.ply");
const sample = readPoints(samplePath);
const tmp = fs.mkdtempSync(path.join(os.tmpdir(), "r3pm-node-client-"));
after(() => fs.rmSync(tmp, { recursive: true, force: true }));

/** Rotation angle (degrees) between two row-major 4x4 transforms, and the distance of
 * their translations. */
function poseError(a, b) {
  let trace = 0;
  for (let i = 0; i < 3; ++i) for (let k = 0; k < 3; ++k) trace += a[4 * i + k] * b[4 * i + k];
  const angle = (Math.acos(Math.min(1, Math.max(-1, (trace - 1) / 2))) * 180) / Math.PI;
  const shift = Math.hypot(a[3] - b[3], a[7] - b[7], a[11] - b[11]);
  return { angle, shift };
}

function groundTruth() {
  return fs
    .readFileSync(path.join(sourceDir, "models", "samples", "angle_bracket_scan.pose.txt"), "utf8")
    .split("\n")
    .filter((l) => l.trim() && !l.startsWith("#"))
    .flatMap((l) => l.trim().split(/\s+/).map(Number));
}

function assertSaneResult(result, what) {
  assert.equal(result.failure, null, `${what}: failed: ${JSON.stringify(result.failure)}`);
  assert.equal(result.cadId, "angle_bracket");
  assert.ok(result.fitness > 0.5, `${what}: fitness ${result.fitness}`);
  const m = result.transform.matrix;
  assert.equal(m.length, 16);
  assert.ok(m.every(Number.isFinite));
  assert.deepEqual(m.slice(12), [0, 0, 0, 1]);
  const { angle, shift } = poseError(m, groundTruth());
  assert.ok(
    angle < 5 && shift < 2,
    `${what}: ${angle.toFixed(2)} deg, ${shift.toFixed(3)} mm from the ground truth`,
  );
  assert.equal(result.pointsReceived, sample.length / 3);
  assert.ok(
    ["aligned", "ambiguous", "rejected"].includes(verdict(result).status),
    `${what}: no verdict`,
  );
}

/** Waits until the server answers serverInfo: it listens before its model and CAD
 * library are loaded (UNAVAILABLE until then). Fails at once when its process `pid`
 * has exited. */
async function waitServing(client, pid) {
  const giveUp = Date.now() + 120000;
  for (;;) {
    try {
      return await client.serverInfo({ deadlineMs: 5000 });
    } catch (error) {
      try {
        process.kill(pid, 0);
      } catch {
        throw new Error(`the server (pid ${pid}) has exited; see its log`);
      }
      if (
        Date.now() > giveUp ||
        (error.code !== status.UNAVAILABLE && error.code !== status.DEADLINE_EXCEEDED)
      )
        throw error;
      await new Promise((resolve) => setTimeout(resolve, 200));
    }
  }
}

describe("offline", () => {
  let client;
  before(() => {
    // Nothing listens on port 1; no call is made: these fail before sending.
    client = new Client("127.0.0.1:1", { deadlineMs: 2000 });
  });
  after(() => client.close());

  test("points: empty, NaN, not an array, wrong shape are rejected before sending", async () => {
    await assert.rejects(client.register("angle_bracket", []), {
      name: "RangeError",
      message: /points is empty/,
    });
    await assert.rejects(client.register("angle_bracket", new Float32Array(0)), {
      name: "RangeError",
      message: /empty/,
    });
    await assert.rejects(
      client.register("angle_bracket", [
        [0, 0, 0],
        [1, NaN, 2],
      ]),
      { name: "RangeError", message: /point 1 has a non-finite y coordinate \(NaN\)/ },
    );
    await assert.rejects(
      client.register("angle_bracket", Float32Array.of(0, 0, 0, 1, 2, Infinity)),
      { name: "RangeError", message: /point 1 has a non-finite z/ },
    );
    await assert.rejects(client.register("angle_bracket", [[0, 0, 1e39]]), {
      name: "RangeError",
      message: /beyond float32/,
    });
    await assert.rejects(client.register("angle_bracket", "scan.ply"), {
      name: "TypeError",
      message:
        /points must be an array of \[x, y, z\] points or a Float32Array.*the string 'scan.ply'/,
    });
    await assert.rejects(client.register("angle_bracket", { length: 3 }), {
      name: "TypeError",
      message: /points must be/,
    });
    await assert.rejects(client.register("angle_bracket", [[0, 0]]), {
      name: "TypeError",
      message: /points\[0\] is an array, not an \[x, y, z\] point/,
    });
    await assert.rejects(client.register("angle_bracket", [[0, "1", 2]]), {
      name: "TypeError",
      message: /points\[0\]\[1\] is the string '1', not a number/,
    });
    await assert.rejects(client.register("angle_bracket", new Float32Array(4)), {
      name: "RangeError",
      message: /4 values, not a multiple of 3/,
    });
  });

  test("cad id and options are checked against the proto", async () => {
    const p = [[0, 0, 0]];
    await assert.rejects(client.register("", p), {
      name: "TypeError",
      message: /cadId must be a non-empty string/,
    });
    await assert.rejects(client.register("angle_bracket", p, { sed: 3 }), {
      name: "TypeError",
      message: /options has no field 'sed'; RegistrationOptions has iterations, points/,
    });
    await assert.rejects(client.register("angle_bracket", p, { refine: "fast" }), {
      name: "TypeError",
      message:
        /options.refine is not a FineMethod: the string 'fast'; one of FINE_METHOD_UNSPECIFIED/,
    });
    await assert.rejects(client.register("angle_bracket", p, { unit: "furlong" }), {
      name: "TypeError",
      message: /options.unit is not a LengthUnit/,
    });
    await assert.rejects(client.register("angle_bracket", p, { iterations: 2.5 }), {
      name: "TypeError",
      message: /options.iterations must be a finite integer/,
    });
    await assert.rejects(client.register("angle_bracket", p, { seed: -1 }), {
      name: "RangeError",
      message: /options.seed must not be negative/,
    });
    await assert.rejects(client.register("angle_bracket", p, { hypotheses: { budgetMs: "5" } }), {
      name: "TypeError",
      message: /options.hypotheses.budgetMs must be a finite number/,
    });
    await assert.rejects(
      client.register("angle_bracket", p, { hypotheses: { sources: ["psychic"] } }),
      { name: "TypeError", message: /options.hypotheses.sources\[0\] is not a HypothesisSource/ },
    );
    await assert.rejects(client.register("angle_bracket", p, { chunkPoints: 0 }), {
      name: "RangeError",
      message: /chunkPoints/,
    });
    await assert.rejects(client.register("angle_bracket", p, { overloadRetries: -1 }), {
      name: "RangeError",
      message: /overloadRetries/,
    });
    await assert.rejects(client.register("angle_bracket", p, { deadlineMs: -5 }), {
      name: "RangeError",
      message: /deadlineMs/,
    });
  });

  test("constructor checks", () => {
    assert.throws(() => new Client(""), { name: "TypeError", message: /address/ });
    assert.throws(() => new Client("h:1", { token: "  " }), {
      name: "RangeError",
      message: /bearer token is empty/,
    });
    assert.throws(() => new Client("h:1", { token: "a b" }), {
      name: "RangeError",
      message: /not printable ASCII/,
    });
    assert.throws(() => new Client("h:1", { tlsCert: "c.pem" }), {
      name: "TypeError",
      message: /tlsCert and tlsKey go together/,
    });
    assert.throws(
      () => new Client("h:1", { tlsCa: path.join(tmp, "missing.pem") }),
      /cannot read the CA file .*ENOENT/,
    );
    assert.throws(
      () => new Client("h:1", { protoPath: path.join(tmp, "none.proto") }),
      /does not exist/,
    );
    assert.throws(() => new Client("h:1", { deadlineMs: "soon" }), {
      name: "RangeError",
      message: /deadlineMs/,
    });
    // The proto also loads from an explicit path (here the repository's).
    new Client("h:1", {
      protoPath: path.join(sourceDir, "proto", "r3pm", "v1", "registration.proto"),
    }).close();
  });

  test("scanChunks: header on the first message only, 65536 points each, endOfScan on the last", () => {
    const count = 2 * CHUNK_POINTS + 5;
    const xyz = new Float32Array(3 * count).map((_, i) => i * 0.25);
    const header = { cadId: "x" };
    const chunks = scanChunks(header, xyz);
    assert.equal(CHUNK_POINTS, 65536);
    assert.deepEqual(
      chunks.map((c) => c.pointsXyz.length),
      [65536 * 12, 65536 * 12, 5 * 12],
    );
    assert.deepEqual(
      chunks.map((c) => c.header === header),
      [true, false, false],
    );
    assert.deepEqual(
      chunks.map((c) => c.endOfScan),
      [false, false, true],
    );
    const bytes = Buffer.concat(chunks.map((c) => c.pointsXyz));
    for (const i of [0, 1, 7, 3 * count - 1]) assert.equal(bytes.readFloatLE(4 * i), xyz[i]);
    // One message when the scan fits one.
    const one = scanChunks(header, Float32Array.of(1, 2, 3));
    assert.equal(one.length, 1);
    assert.equal(one[0].endOfScan, true);
    assert.deepEqual([...toFloat32([[1, 2, 3, 99]])], [1, 2, 3]);
  });

  test('verdict() names the status, "unknown" without one', () => {
    assert.deepEqual(
      verdict({ verdict: { status: "VERDICT_STATUS_ALIGNED", score: 0.9, margin: 0.2 } }),
      { status: "aligned", score: 0.9, margin: 0.2 },
    );
    assert.equal(verdict({ verdict: { status: "VERDICT_STATUS_AMBIGUOUS" } }).status, "ambiguous");
    assert.equal(verdict({ verdict: { status: 3 } }).status, "rejected");
    assert.deepEqual(verdict({ verdict: null }), { status: "unknown", score: 0, margin: 0 });
    assert.equal(verdict({ verdict: { status: "VERDICT_STATUS_UNSPECIFIED" } }).status, "unknown");
  });

  test("readPoints: binary sample, ascii PLY, binary with more properties, xyz text", () => {
    const header = fs.readFileSync(samplePath).subarray(0, 200).toString("latin1");
    const count = Number(/element vertex (\d+)/.exec(header)[1]);
    assert.equal(sample.length, 3 * count);
    assert.ok(sample.every(Number.isFinite));
    const points = Array.from({ length: 50 }, (_, i) => [
      sample[3 * i],
      sample[3 * i + 1],
      sample[3 * i + 2],
    ]);
    const expected = Float32Array.from(points.flat());

    const ascii = path.join(tmp, "ascii.ply");
    fs.writeFileSync(
      ascii,
      "ply\nformat ascii 1.0\ncomment t\nelement vertex 50\nproperty float x\nproperty float y\n" +
        "property float z\nproperty uchar red\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n" +
        points.map((p) => `${p.map((v) => v.toPrecision(9)).join(" ")} 7`).join("\n") +
        "\n",
    );
    assert.deepEqual(readPoints(ascii), expected);

    // double z before x, a uchar and a short between: offsets must be right.
    const record = 1 + 8 + 2 + 4 + 4;
    const body = Buffer.alloc(50 * record);
    points.forEach(([x, y, z], i) => {
      const o = i * record;
      body.writeUInt8(200, o);
      body.writeDoubleLE(z, o + 1);
      body.writeInt16LE(-3, o + 9);
      body.writeFloatLE(x, o + 11);
      body.writeFloatLE(y, o + 15);
    });
    const binary = path.join(tmp, "binary.ply");
    fs.writeFileSync(
      binary,
      Buffer.concat([
        Buffer.from(
          "ply\nformat binary_little_endian 1.0\nelement vertex 50\n" +
            "property uchar flag\nproperty double z\nproperty short s\nproperty float x\nproperty float y\nend_header\n",
        ),
        body,
      ]),
    );
    assert.deepEqual(readPoints(binary), expected);

    const xyzFile = path.join(tmp, "scan.xyz");
    fs.writeFileSync(
      xyzFile,
      "# x y z\n" +
        points.map((p) => p.map((v) => v.toPrecision(9)).join(", ")).join("\n") +
        "\n\n",
    );
    assert.deepEqual(readPoints(xyzFile), expected);

    const list = path.join(tmp, "list.ply");
    fs.writeFileSync(
      list,
      "ply\nformat ascii 1.0\nelement vertex 1\nproperty list uchar float x\nend_header\n",
    );
    assert.throws(() => readPoints(list), /list property in the vertex element is not supported/);
    const truncated = path.join(tmp, "truncated.ply");
    fs.writeFileSync(
      truncated,
      "ply\nformat binary_little_endian 1.0\nelement vertex 9\nproperty float x\nproperty float y\n" +
        "property float z\nend_header\n\0\0\0\0",
    );
    assert.throws(() => readPoints(truncated), /truncated/);
  });
});

describe("fake server", () => {
  // A grpc-js server with the same proto that records what the client sends and
  // answers as each test sets `behaviour`.
  let server;
  let address;
  let received;
  let behaviour;
  before(async () => {
    const definition = protoLoader.loadSync(
      path.join(clientDir, "proto", "r3pm", "v1", "registration.proto"),
      { keepCase: false, longs: Number, enums: String, defaults: true, oneofs: true },
    );
    const service = grpc.loadPackageDefinition(definition).r3pm.v1.Registration.service;
    server = new grpc.Server();
    server.addService(service, {
      Register(call, callback) {
        const attempt = { metadata: call.metadata.getMap(), chunks: [] };
        received.push(attempt);
        call.on("data", (chunk) => attempt.chunks.push(chunk));
        call.on("end", () => behaviour(callback, attempt, received.length));
      },
      RegisterStream(call) {
        call.end();
      },
      ListCadModels(call, callback) {
        callback(null, { models: [] });
      },
      GetServerInfo(call, callback) {
        callback(null, {});
      },
    });
    const port = await new Promise((resolve, reject) =>
      server.bindAsync("127.0.0.1:0", grpc.ServerCredentials.createInsecure(), (error, p) =>
        error ? reject(error) : resolve(p),
      ),
    );
    address = `127.0.0.1:${port}`;
  });
  after(() => server.forceShutdown());

  const ok = (callback) =>
    callback(null, {
      cadId: "fake",
      fitness: 0.75,
      verdict: { status: "VERDICT_STATUS_ALIGNED", score: 0.8 },
    });
  const overloaded = (pushback) => (callback) => {
    const metadata = new grpc.Metadata();
    if (pushback !== undefined) metadata.set("grpc-retry-pushback-ms", String(pushback));
    callback({ code: grpc.status.RESOURCE_EXHAUSTED, details: "at the in-flight limit", metadata });
  };

  test("header fields, chunks, endOfScan and the bearer token reach the server", async () => {
    received = [];
    behaviour = ok;
    const client = new Client(address, { token: " fake-token-0123 \n", deadlineMs: 10000 });
    try {
      const count = CHUNK_POINTS + 7;
      const points = Array.from({ length: count }, (_, i) => [i, -i / 2, 0.125]);
      const result = await client.register("bracket", points, {
        requestId: "line-4/part-17",
        unit: "m",
        seed: 7,
        iterations: 8,
        refine: "icp",
        coarseMethod: 2,
        tolerance: 0.5,
        hypotheses: { budgetMs: 20, sources: ["network", "PLANE_FACES"] },
        sensorPosition: { x: 1, y: 2, z: 3 },
        initialGuess: { matrix: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1] },
      });
      assert.equal(result.fitness, 0.75);
      assert.equal(verdict(result).status, "aligned");
      assert.equal(received.length, 1);
      const [{ metadata, chunks }] = received;
      assert.equal(metadata.authorization, "Bearer fake-token-0123");
      assert.deepEqual(
        chunks.map((c) => c.pointsXyz.length / 12),
        [CHUNK_POINTS, 7],
      );
      assert.deepEqual(
        chunks.map((c) => c.endOfScan),
        [false, true],
      );
      assert.equal(chunks[1].header, null);
      const h = chunks[0].header;
      assert.equal(h.cadId, "bracket");
      assert.equal(h.requestId, "line-4/part-17");
      assert.equal(h.unit, "LENGTH_UNIT_METRE");
      assert.equal(h.expectedPoints, 0);
      assert.equal(h.options.seed, 7);
      assert.equal(h.options.iterations, 8);
      assert.equal(h.options.refine, "FINE_METHOD_ICP");
      assert.equal(h.options.coarseMethod, "COARSE_METHOD_NONE");
      assert.equal(h.options.tolerance, 0.5);
      assert.deepEqual(h.options.hypotheses.sources, [
        "HYPOTHESIS_SOURCE_NETWORK",
        "HYPOTHESIS_SOURCE_PLANE_FACES",
      ]);
      assert.equal(h.options.hypotheses.budgetMs, 20);
      assert.deepEqual(h.options.sensorPosition, { x: 1, y: 2, z: 3 });
      assert.equal(h.options.initialGuess.matrix.length, 16);
      const bytes = Buffer.concat(chunks.map((c) => c.pointsXyz));
      assert.equal(bytes.readFloatLE(12 * (count - 1)), count - 1);
      assert.equal(bytes.readFloatLE(12 * (count - 1) + 4), -(count - 1) / 2);
      assert.equal(bytes.readFloatLE(8), 0.125);
    } finally {
      client.close();
    }
  });

  test("no token, no authorization header; defaults leave the options unset", async () => {
    received = [];
    behaviour = ok;
    const client = new Client(address);
    try {
      await client.register("bracket", Float32Array.of(1, 2, 3));
      const [{ metadata, chunks }] = received;
      assert.equal(metadata.authorization, undefined);
      assert.equal(chunks.length, 1);
      assert.equal(chunks[0].endOfScan, true);
      assert.equal(chunks[0].header.unit, "LENGTH_UNIT_UNSPECIFIED");
      assert.equal(chunks[0].header.requestId, "");
      assert.equal(chunks[0].header.options.seed, 0);
      assert.equal(chunks[0].header.options.hypotheses, null);
    } finally {
      client.close();
    }
  });

  test("RESOURCE_EXHAUSTED with a retry pushback: sent again after that pause, up to overloadRetries", async () => {
    const client = new Client(address, { deadlineMs: 10000 });
    try {
      received = [];
      behaviour = (callback, attempt, n) => (n <= 2 ? overloaded(150)(callback) : ok(callback));
      let started = Date.now();
      const result = await client.register("bracket", [[1, 2, 3]]);
      assert.equal(result.fitness, 0.75);
      assert.equal(received.length, 3);
      assert.ok(
        Date.now() - started >= 290,
        `retried after ${Date.now() - started} ms, not after 2 x 150 ms`,
      );
      // Each attempt sends the whole scan again.
      assert.ok(
        received.every((a) => a.chunks.length === 1 && a.chunks[0].header.cadId === "bracket"),
      );

      received = [];
      behaviour = overloaded(20);
      started = Date.now();
      await assert.rejects(
        client.register("bracket", [[1, 2, 3]], { overloadRetries: 1 }),
        (error) => {
          assert.equal(error.code, status.RESOURCE_EXHAUSTED);
          assert.equal(error.details, "at the in-flight limit");
          assert.equal(r3pm.retryPushbackMs(error), 20);
          return true;
        },
      );
      assert.equal(received.length, 2);

      received = [];
      behaviour = overloaded(undefined); // no pushback: not retried
      await assert.rejects(client.register("bracket", [[1, 2, 3]]), {
        code: status.RESOURCE_EXHAUSTED,
      });
      assert.equal(received.length, 1);

      received = [];
      behaviour = (callback) => callback({ code: grpc.status.INVALID_ARGUMENT, details: "bad" });
      await assert.rejects(client.register("bracket", [[1, 2, 3]]), {
        code: status.INVALID_ARGUMENT,
        details: "bad",
      });
      assert.equal(received.length, 1);
    } finally {
      client.close();
    }
  });

  test("deadlineMs ends a call the server does not answer", async () => {
    received = [];
    behaviour = () => {}; // never answers
    const client = new Client(address, { deadlineMs: 300 });
    try {
      await assert.rejects(client.register("bracket", [[1, 2, 3]]), {
        code: status.DEADLINE_EXCEEDED,
      });
      await assert.rejects(client.register("bracket", [[1, 2, 3]], { deadlineMs: 100 }), {
        code: status.DEADLINE_EXCEEDED,
      });
    } finally {
      client.close();
    }
  });
});

describe("real server", () => {
  const address = env("R3PM_TEST_ADDRESS");
  const token = env("R3PM_TEST_TOKEN");
  let client;
  let info;
  before(async () => {
    client = new Client(address, { token, deadlineMs: 60000 });
    info = await waitServing(client, Number(env("R3PM_TEST_SERVER_PID")));
  });
  after(() => client.close());

  test("serverInfo", () => {
    assert.ok(info.modelVersion, "no model version");
    assert.ok(info.cadLibrary.cadIds.includes("angle_bracket"));
    assert.ok(info.limits.maxScanPoints > 0);
    assert.ok(
      info.limits.maxMessageBytes > CHUNK_POINTS * 12,
      "a chunk would not fit the message limit",
    );
    assert.ok(info.build.version);
  });

  test("register the sample scan", async () => {
    const result = await client.register("angle_bracket", sample, {
      requestId: "node-sample",
      seed: 1,
    });
    assertSaneResult(result, "sample");
    assert.equal(result.requestId, "node-sample");
    assert.equal(result.modelVersion, info.modelVersion);
    assert.equal(result.unit, "LENGTH_UNIT_MILLIMETRE");
    assert.ok(result.stageTimes.totalMs > 0);
  });

  test("register as [x, y, z] arrays in 80 messages (more than the call buffers), the count checked by the server", async () => {
    const points = [];
    for (let i = 0; i < sample.length; i += 3)
      points.push([sample[i], sample[i + 1], sample[i + 2]]);
    const result = await client.register("angle_bracket", points, {
      chunkPoints: 50,
      expectedPoints: points.length,
      seed: 1,
      unit: "mm",
    });
    assertSaneResult(result, "chunked");
    await assert.rejects(
      client.register("angle_bracket", points, {
        chunkPoints: 1000,
        expectedPoints: points.length + 1,
      }),
      { code: status.INVALID_ARGUMENT },
    );
  });

  test("allowNonFinite sends NaN points for the server to drop", async () => {
    const withNaN = new Float32Array(sample.length + 3);
    withNaN.set(sample);
    withNaN.fill(NaN, sample.length);
    const result = await client.register("angle_bracket", withNaN, { allowNonFinite: true });
    assert.equal(result.nonFiniteDropped, 1);
    assert.equal(result.pointsReceived, sample.length / 3 + 1);
    assert.ok(result.fitness > 0.5);
  });

  test("listCadModels", async () => {
    const { models } = await client.listCadModels();
    const bracket = models.find((m) => m.cadId === "angle_bracket");
    assert.ok(bracket, `angle_bracket not in ${models.map((m) => m.cadId)}`);
    assert.ok(bracket.boundingBoxDiagonal > 0);
    assert.deepEqual(
      models.map((m) => m.cadId),
      [...models.map((m) => m.cadId)].sort(),
    );
  });

  test("registerStream: two scans over one stream, results in order", async () => {
    const results = [];
    for await (const result of client.registerStream([
      { cadId: "angle_bracket", points: sample, options: { requestId: "first", seed: 1 } },
      {
        cadId: "angle_bracket",
        points: sample,
        options: { requestId: "second", seed: 2, chunkPoints: 1500 },
      },
    ]))
      results.push(result);
    assert.deepEqual(
      results.map((r) => [r.scanIndex, r.requestId]),
      [
        [0, "first"],
        [1, "second"],
      ],
    );
    results.forEach((r, i) => assertSaneResult(r, `stream scan ${i}`));
  });

  test("registerStream: an async source; a failing scan gets its failure and the stream goes on", async () => {
    async function* scans() {
      yield { cadId: "angle_bracket", points: sample };
      yield { cadId: "no-such-part", points: sample };
      yield { cadId: "angle_bracket", points: sample };
    }
    const results = [];
    for await (const result of client.registerStream(scans())) results.push(result);
    assert.equal(results.length, 3);
    assertSaneResult(results[0], "stream scan 0");
    assert.equal(results[1].failure.codeName, "NOT_FOUND");
    assert.match(results[1].failure.message, /no-such-part/);
    assertSaneResult(results[2], "stream scan 2");
  });

  test("registerStream: a scan with bad input is not sent; the ones before it come back, then the error", async () => {
    const results = [];
    await assert.rejects(
      async () => {
        for await (const result of client.registerStream([
          { cadId: "angle_bracket", points: sample },
          { cadId: "angle_bracket", points: [] },
          { cadId: "angle_bracket", points: sample },
        ]))
          results.push(result);
      },
      { name: "RangeError", message: /scans\[1\]\.points is empty/ },
    );
    assert.equal(results.length, 1);
    assertSaneResult(results[0], "stream scan 0");
    await assert.rejects(
      async () => {
        for await (const result of client.registerStream(42)) results.push(result);
      },
      { name: "TypeError", message: /scans must be an array or \(async\) iterable/ },
    );
    await assert.rejects(
      async () => {
        for await (const result of client.registerStream([
          { cadId: "angle_bracket", points: sample, options: { overloadRetries: 2 } },
        ])) {
          results.push(result);
        }
      },
      { name: "TypeError", message: /overloadRetries and deadlineMs belong to register/ },
    );
  });

  test("registerStream: breaking out early cancels the stream", async () => {
    let got = 0;
    for await (const result of client.registerStream([
      { cadId: "angle_bracket", points: sample },
      { cadId: "angle_bracket", points: sample },
    ])) {
      assert.equal(result.scanIndex, 0);
      ++got;
      break;
    }
    assert.equal(got, 1);
    // The channel still works.
    assert.ok((await client.listCadModels()).models.length > 0);
  });

  test("unknown cad id: NOT_FOUND naming the id", async () => {
    await assert.rejects(client.register("flange2-typo", sample), (error) => {
      assert.equal(error.code, status.NOT_FOUND);
      assert.match(error.details, /flange2-typo/);
      return true;
    });
  });

  test("empty points and NaN are rejected client-side", async () => {
    await assert.rejects(client.register("angle_bracket", []), {
      name: "RangeError",
      message: /empty/,
    });
    await assert.rejects(client.register("angle_bracket", [[1, 2, NaN]]), {
      name: "RangeError",
      message: /non-finite/,
    });
  });

  test("without the token: UNAUTHENTICATED", async () => {
    const anonymous = new Client(address, { deadlineMs: 10000 });
    try {
      await assert.rejects(anonymous.serverInfo(), { code: status.UNAUTHENTICATED });
      await assert.rejects(anonymous.register("angle_bracket", sample), {
        code: status.UNAUTHENTICATED,
      });
      const wrong = new Client(address, { token: "x".repeat(64), deadlineMs: 10000 });
      await assert.rejects(wrong.listCadModels(), { code: status.UNAUTHENTICATED });
      wrong.close();
    } finally {
      anonymous.close();
    }
  });

  test("example.js registers the sample and prints transform, fitness and verdict", async () => {
    const { stdout } = await promisify(execFile)(
      process.execPath,
      [path.join(clientDir, "example.js"), "--server", address, samplePath],
      { env: { ...process.env, R3PM_TOKEN: token }, timeout: 60000 },
    );
    assert.match(stdout, /^transform \(scan -> angle_bracket, mm\):\n( +-?\d+\.\d+){4}\n/);
    assert.match(stdout, /\n {2}0\.000000 0\.000000 0\.000000 1\.000000\n/);
    const fitness = Number(/fitness (\d\.\d+)/.exec(stdout)[1]);
    assert.ok(fitness > 0.5, stdout);
    assert.match(
      stdout,
      /verdict: (aligned|ambiguous|rejected) \(score \d\.\d{3}, margin -?\d\.\d{3}\)/,
    );
    await assert.rejects(
      promisify(execFile)(
        process.execPath,
        [path.join(clientDir, "example.js"), "--server", address, "--cad", "nope", samplePath],
        { env: { ...process.env, R3PM_TOKEN: token }, timeout: 60000 },
      ),
      (error) => error.code === 1 && /error: NOT_FOUND: .*nope/.test(error.stderr),
    );
  });
});

describe("real server at its in-flight limit", () => {
  const address = env("R3PM_TEST_OVERLOAD_ADDRESS");
  let client;
  before(async () => {
    client = new Client(address, { deadlineMs: 60000 });
    await waitServing(client, Number(env("R3PM_TEST_OVERLOAD_SERVER_PID")));
  });
  after(() => client.close());

  test("RESOURCE_EXHAUSTED carries a pushback; with retries every scan gets through", async () => {
    const once = await Promise.allSettled(
      [1, 2, 3, 4].map(() => client.register("angle_bracket", sample, { overloadRetries: 0 })),
    );
    const rejected = once.filter((o) => o.status === "rejected").map((o) => o.reason);
    assert.ok(
      rejected.length > 0,
      "four scans at once to a server with an in-flight limit of 1 all got through",
    );
    for (const error of rejected) {
      assert.equal(error.code, status.RESOURCE_EXHAUSTED, error.message);
      assert.ok(r3pm.retryPushbackMs(error) >= 10, `pushback ${r3pm.retryPushbackMs(error)}`);
    }
    // Enough retries for the slowest build (sanitizers): the pushback follows the
    // server's running mean, which starts below what a slow registration takes.
    const retried = await Promise.allSettled(
      [1, 2, 3].map(() => client.register("angle_bracket", sample, { overloadRetries: 1000 })),
    );
    for (const o of retried) assert.equal(o.status, "fulfilled", o.reason && o.reason.message);
    retried.forEach((o) => assertSaneResult(o.value, "after back-off"));
  });
});
