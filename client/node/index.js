"use strict";
/**
 * A small Node.js client for the r3pm registration service (API: proto/r3pm/v1).
 *
 *     const { Client, readPoints, verdict } = require("r3pm-client");
 *     const client = new Client("localhost:50051");
 *     // in an async function:
 *     const result = await client.register("angle_bracket", readPoints("scan.ply"));
 *
 * `result` is an r3pm.v1.RegistrationResult as a plain object with camelCase
 * field names: result.transform.matrix (16 numbers, row-major, scan -> CAD
 * frame), result.fitness, result.inlierRmse, ...; enums are their names
 * (result.verdict.status === 'VERDICT_STATUS_ALIGNED'), 64-bit integers are
 * numbers. verdict(result) -> {status: 'aligned'|'ambiguous'|'rejected'|'unknown',
 * score, margin}.
 *
 * The service's .proto is read at run time: from `options.protoPath`, else from
 * proto/r3pm/v1/registration.proto beside this file (where `npm pack` copies it),
 * else from the repository's proto/ two folders up.
 */

const fs = require("node:fs");
const os = require("node:os");
const path = require("node:path");
const grpc = require("@grpc/grpc-js");
const protoLoader = require("@grpc/proto-loader");

/** Points per message: 768 KiB, far below the server's message limit (as the Python client). */
const CHUNK_POINTS = 65536;

const PROTO_FILE = path.join("r3pm", "v1", "registration.proto");
const PROTO_CANDIDATES = [
  path.join(__dirname, "proto", PROTO_FILE),
  path.join(__dirname, "..", "..", "proto", PROTO_FILE),
];
const LOADER_OPTIONS = {
  keepCase: false,
  longs: Number,
  enums: String,
  defaults: true,
  oneofs: true,
};
const PKG = "r3pm.v1.";

const definitions = new Map(); // resolved proto path -> proto-loader package definition

/** The proto file to load: the given one, or the first of PROTO_CANDIDATES that exists. */
function resolveProto(protoPath) {
  if (protoPath !== undefined) {
    if (typeof protoPath !== "string" || !protoPath)
      throw new TypeError("protoPath must be a file path");
    const resolved = path.resolve(protoPath);
    if (!fs.existsSync(resolved)) throw new Error(`the proto file '${resolved}' does not exist`);
    return resolved;
  }
  const found = PROTO_CANDIDATES.find((p) => fs.existsSync(p));
  if (!found) {
    throw new Error(
      `cannot find r3pm/v1/registration.proto (looked at ${PROTO_CANDIDATES.join(", ")}); ` +
        "copy the repository's proto/ folder beside index.js, or pass protoPath",
    );
  }
  return found;
}

/** The package definition of a proto file, loaded once. Imports resolve from the
 * folder that holds r3pm/ (two levels above r3pm/v1/), as protoc's -I proto does. */
function loadDefinition(protoPath) {
  const file = resolveProto(protoPath);
  let definition = definitions.get(file);
  if (!definition) {
    const root = path.resolve(path.dirname(file), "..", "..");
    definition = protoLoader.loadSync(file, {
      ...LOADER_OPTIONS,
      includeDirs: [root, path.dirname(file)],
    });
    definitions.set(file, definition);
  }
  return definition;
}

function describe(value) {
  if (value === null) return "null";
  if (Array.isArray(value)) return "an array";
  if (ArrayBuffer.isView(value)) return `a ${value.constructor.name}`;
  if (typeof value === "object")
    return `a ${value.constructor ? value.constructor.name : "object"}`;
  if (typeof value === "string") return `the string '${value}'`;
  return `${typeof value} ${String(value)}`;
}

/**
 * The points of a scan as packed float32 x y z, checked: an array of [x, y, z]
 * (further columns are ignored) or a flat Float32Array/Float64Array of xyz.
 * Throws TypeError for the wrong kind of value, RangeError for an empty scan or
 * a NaN/infinite coordinate (unless allowNonFinite: the server drops those
 * points and counts them in nonFiniteDropped).
 * @param {ArrayLike<number>[] | Float32Array | Float64Array} points
 * @param {string} [what] the name used in error messages
 * @param {boolean} [allowNonFinite]
 * @returns {Float32Array}
 */
function toFloat32(points, what = "points", allowNonFinite = false) {
  let xyz;
  if (points instanceof Float32Array || points instanceof Float64Array) {
    if (points.length % 3 !== 0) {
      throw new RangeError(
        `${what} has ${points.length} values, not a multiple of 3 (packed x y z)`,
      );
    }
    xyz = points instanceof Float32Array ? points : Float32Array.from(points);
  } else if (Array.isArray(points)) {
    xyz = new Float32Array(points.length * 3);
    for (let i = 0; i < points.length; ++i) {
      const p = points[i];
      if (p === null || typeof p !== "object" || typeof p.length !== "number" || p.length < 3) {
        throw new TypeError(`${what}[${i}] is ${describe(p)}, not an [x, y, z] point`);
      }
      for (let k = 0; k < 3; ++k) {
        if (typeof p[k] !== "number") {
          throw new TypeError(`${what}[${i}][${k}] is ${describe(p[k])}, not a number`);
        }
        xyz[3 * i + k] = p[k];
      }
    }
  } else {
    throw new TypeError(
      `${what} must be an array of [x, y, z] points or a Float32Array of packed xyz, ` +
        `not ${describe(points)}`,
    );
  }
  if (xyz.length === 0) throw new RangeError(`${what} is empty: a scan needs at least one point`);
  if (!allowNonFinite) {
    for (let i = 0; i < xyz.length; ++i) {
      if (!Number.isFinite(xyz[i])) {
        const point = Math.floor(i / 3);
        const source = Array.isArray(points) ? points[point][i % 3] : points[i];
        throw new RangeError(
          `${what}: point ${point} has a non-finite ${"xyz"[i % 3]} coordinate ` +
            `(${source}${Number.isFinite(source) ? ", beyond float32" : ""}); ` +
            "drop it, or pass allowNonFinite: true to let the server drop it",
        );
      }
    }
  }
  return xyz;
}

/** Packed little-endian float32 bytes of `xyz` (no copy on little-endian hosts). */
function packPoints(xyz) {
  const bytes = Buffer.from(xyz.buffer, xyz.byteOffset, xyz.byteLength);
  return os.endianness() === "LE" ? bytes : Buffer.from(bytes).swap32();
}

/**
 * The messages of one scan: the header with the first points, then the rest,
 * endOfScan on the last (as the Python client's scan_chunks).
 * @param {object} header an r3pm.v1.ScanHeader
 * @param {Float32Array} xyz
 * @param {number} [chunkPoints]
 * @returns {Array<{header?: object, pointsXyz: Buffer, endOfScan: boolean}>}
 */
function scanChunks(header, xyz, chunkPoints = CHUNK_POINTS) {
  const bytes = packPoints(xyz);
  const count = xyz.length / 3;
  const chunks = [];
  let begin = 0;
  do {
    const end = Math.min(count, begin + chunkPoints);
    const chunk = { pointsXyz: bytes.subarray(begin * 12, end * 12), endOfScan: end === count };
    if (begin === 0) chunk.header = header;
    chunks.push(chunk);
    begin = end;
  } while (begin < count);
  return chunks;
}

const UNIT_ALIASES = { mm: "MILLIMETRE", cm: "CENTIMETRE", m: "METRE", in: "INCH" };

/** Checks `value` against the message type `typeName` of `definition` and returns a
 * copy with enum values as their full names: unknown fields, values of the wrong
 * type and unknown enum names throw TypeError naming the field (protobuf.js would
 * drop them silently). Enums also take the number or the name without its prefix,
 * any case ('gicp' for FINE_METHOD_GICP; units also 'mm', 'cm', 'm', 'in'). */
function checkMessage(definition, typeName, value, where, besides = "") {
  if (value === null || typeof value !== "object" || Array.isArray(value)) {
    throw new TypeError(`${where} must be an object (${typeName}), not ${describe(value)}`);
  }
  const fields = new Map(definition[PKG + typeName].type.field.map((f) => [f.name, f]));
  const out = {};
  for (const [key, v] of Object.entries(value)) {
    if (v === undefined) continue;
    const field = fields.get(key);
    if (!field) {
      throw new TypeError(
        `${where} has no field '${key}'; ${typeName} has ${[...fields.keys()].join(", ")}` +
          (besides ? ` (${besides})` : ""),
      );
    }
    const name = `${where}.${key}`;
    if (field.label === "LABEL_REPEATED") {
      if (!Array.isArray(v)) throw new TypeError(`${name} must be an array, not ${describe(v)}`);
      out[key] = v.map((e, i) => checkField(definition, field, e, `${name}[${i}]`));
    } else {
      out[key] = checkField(definition, field, v, name);
    }
  }
  return out;
}

const STRING_FIELD = { type: "TYPE_STRING" };
const UINT64_FIELD = { type: "TYPE_UINT64" };

function checkField(definition, field, v, name) {
  switch (field.type) {
    case "TYPE_MESSAGE":
      return checkMessage(definition, field.typeName, v, name);
    case "TYPE_ENUM":
      return enumName(definition, field.typeName, v, name);
    case "TYPE_BOOL":
      if (typeof v !== "boolean")
        throw new TypeError(`${name} must be true or false, not ${describe(v)}`);
      return v;
    case "TYPE_STRING":
      if (typeof v !== "string")
        throw new TypeError(`${name} must be a string, not ${describe(v)}`);
      return v;
    default: {
      const integer = !/DOUBLE|FLOAT/.test(field.type);
      const unsigned = /UINT|FIXED/.test(field.type);
      if (integer && (typeof v === "bigint" || (typeof v === "string" && /^-?\d+$/.test(v)))) {
        if (unsigned && String(v).startsWith("-"))
          throw new RangeError(`${name} must not be negative, not ${v}`);
        return String(v);
      }
      if (typeof v !== "number" || !Number.isFinite(v) || (integer && !Number.isInteger(v))) {
        throw new TypeError(
          `${name} must be a finite ${integer ? "integer" : "number"}, not ${describe(v)}`,
        );
      }
      if (unsigned && v < 0) throw new RangeError(`${name} must not be negative, not ${v}`);
      return v;
    }
  }
}

function enumName(definition, typeName, v, name) {
  const values = definition[PKG + typeName].type.value;
  if (typeof v === "number") {
    const known = values.find((e) => e.number === v);
    if (known) return known.name;
  } else if (typeof v === "string") {
    const prefix = values[0].name.replace(/UNSPECIFIED$/, "");
    const wanted = v.toUpperCase();
    const alias = typeName === "LengthUnit" ? UNIT_ALIASES[v.toLowerCase()] : undefined;
    const known = values.find(
      (e) => e.name === wanted || e.name === prefix + wanted || e.name === prefix + alias,
    );
    if (known) return known.name;
  }
  throw new TypeError(
    `${name} is not a ${typeName}: ${describe(v)}; one of ${values.map((e) => e.name).join(", ")}`,
  );
}

function readPem(value, what) {
  if (Buffer.isBuffer(value)) return value;
  if (typeof value !== "string" || !value)
    throw new TypeError(`${what} must be a PEM file path or a Buffer`);
  try {
    return fs.readFileSync(value);
  } catch (error) {
    throw new Error(`cannot read the ${what} '${value}': ${error.code || error.message}`);
  }
}

function checkDeadline(ms, what) {
  if (ms === undefined || ms === null || ms === 0) return undefined;
  if (typeof ms !== "number" || !(ms > 0) || !Number.isFinite(ms)) {
    throw new RangeError(`${what} must be a positive number of milliseconds, not ${describe(ms)}`);
  }
  return ms;
}

/** The pause in ms a RESOURCE_EXHAUSTED error asks for (its grpc-retry-pushback-ms
 * trailer), or null. */
function retryPushbackMs(error) {
  if (!error || error.code !== grpc.status.RESOURCE_EXHAUSTED || !error.metadata) return null;
  const [value] = error.metadata.get("grpc-retry-pushback-ms");
  return typeof value === "string" && /^\d+$/.test(value) ? Number(value) : null;
}

/** Writes `messages` to `call`, waiting for 'drain' when its buffer is full; stops
 * (returning false) as soon as the call has ended, e.g. when the server answered
 * early with an error. */
async function writeAll(call, messages, ended) {
  for (const message of messages) {
    if (ended.done) return false;
    if (!call.write(message)) {
      await new Promise((resolve) => {
        const wake = () => {
          call.removeListener("drain", wake);
          ended.waiters.delete(wake);
          resolve();
        };
        call.on("drain", wake);
        ended.waiters.add(wake);
      });
    }
  }
  return !ended.done;
}

/** A flag set when `call` reports its status, waking writeAll's waiters. */
function watchEnd(call) {
  const ended = { done: false, waiters: new Set() };
  call.on("status", () => {
    ended.done = true;
    for (const wake of [...ended.waiters]) wake();
  });
  return ended;
}

const VERDICTS = {
  VERDICT_STATUS_ALIGNED: "aligned",
  VERDICT_STATUS_AMBIGUOUS: "ambiguous",
  VERDICT_STATUS_REJECTED: "rejected",
};
const VERDICT_NUMBERS = {
  1: "VERDICT_STATUS_ALIGNED",
  2: "VERDICT_STATUS_AMBIGUOUS",
  3: "VERDICT_STATUS_REJECTED",
};

/**
 * The verdict of a RegistrationResult as the CLI's JSON gives it; status
 * 'unknown' when the server sent none (an older server).
 * @param {RegistrationResult} result
 * @returns {{status: 'aligned'|'ambiguous'|'rejected'|'unknown', score: number, margin: number}}
 */
function verdict(result) {
  const v = /** @type {any} */ ((result && result.verdict) || {});
  const name = typeof v.status === "number" ? VERDICT_NUMBERS[v.status] : v.status;
  return { status: VERDICTS[name] || "unknown", score: v.score || 0, margin: v.margin || 0 };
}

/**
 * @typedef {object} ClientOptions
 * @property {string} [token] bearer token, sent with every call as "authorization: Bearer <token>"
 * @property {string|Buffer} [tlsCa] PEM CA certificates (file path or contents) that verify
 *   the server; makes the channel TLS
 * @property {string|Buffer} [tlsCert] PEM client certificate for mutual TLS (with tlsKey)
 * @property {string|Buffer} [tlsKey] PEM private key of tlsCert
 * @property {string} [tlsServerName] name the server's certificate must carry when it is not
 *   the address's host
 * @property {boolean} [tls] TLS verified against the default roots (implied by any tls* option)
 * @property {number} [deadlineMs] deadline of each call in ms; none when absent
 * @property {string} [protoPath] the registration.proto to load
 * @property {object} [channelOptions] extra gRPC channel options ('grpc.*' keys)
 */

/**
 * @typedef {object} RegisterOptions
 * Any field of r3pm.v1.RegistrationOptions in camelCase (iterations, points,
 * tolerance, refine, coarseMethod, seed, initialGuess: {matrix: [16 numbers]},
 * hypotheses: {budgetMs, sources, acceptScore, ambiguityMargin},
 * sensorPosition: {x, y, z}), and:
 * @property {string} [requestId] echoed in the result and the server's logs
 * @property {string|number} [unit] the scan's unit: 'mm', 'cm', 'm', 'in' or a LengthUnit name
 * @property {number} [expectedPoints] set to have the server check the point count
 * @property {number} [overloadRetries] times a RESOURCE_EXHAUSTED answer with a retry
 *   pushback is retried after that pause (default 3)
 * @property {number} [chunkPoints] points per message (default 65536)
 * @property {boolean} [allowNonFinite] send NaN/infinite points for the server to drop
 *   instead of rejecting them
 * @property {number} [deadlineMs] this call's deadline, overriding the client's
 */

/**
 * @typedef {object} RegistrationResult
 * An r3pm.v1.RegistrationResult (see proto/r3pm/v1/registration.proto), camelCase.
 * @property {string} requestId
 * @property {string} cadId
 * @property {string} modelVersion
 * @property {{matrix: number[]}} transform 4x4 row-major, scan -> CAD frame, in the scan's unit
 * @property {number} fitness
 * @property {number} inlierRmse meaningful only when inlierRmseDefined
 * @property {boolean} inlierRmseDefined
 * @property {number} chamferDistance
 * @property {number} tolerance
 * @property {number} inlierCount
 * @property {number} pointsReceived
 * @property {number} nonFiniteDropped
 * @property {number} pointsUsed
 * @property {object} stageTimes
 * @property {string} unit a LengthUnit name
 * @property {number} scanIndex
 * @property {{code: number, codeName: string, message: string}|null} failure set only in
 *   registerStream results of failed scans
 * @property {{status: string, score: number, margin: number, scanShare: number,
 *   seenShare: number, seenThrough: number, visibility: boolean}|null} verdict
 * @property {object|null} runnerUp
 * @property {object|null} hypotheses
 */

/**
 * @typedef {object} Scan
 * @property {string} cadId
 * @property {ArrayLike<number>[] | Float32Array | Float64Array} points
 * @property {RegisterOptions} [options] as for register(), less overloadRetries and deadlineMs
 */

class Client {
  /**
   * @param {string} address host:port (any gRPC target)
   * @param {ClientOptions} [options]
   */
  constructor(address, options = {}) {
    if (typeof address !== "string" || !address)
      throw new TypeError("address must be a host:port string");
    const {
      token,
      tlsCa,
      tlsCert,
      tlsKey,
      tlsServerName,
      tls,
      deadlineMs,
      protoPath,
      channelOptions,
    } = options;
    if (Boolean(tlsCert) !== Boolean(tlsKey))
      throw new TypeError("tlsCert and tlsKey go together (mutual TLS)");
    this._deadlineMs = checkDeadline(deadlineMs, "deadlineMs");
    this._token = undefined;
    if (token !== undefined && token !== null) {
      if (typeof token !== "string") throw new TypeError("token must be a string");
      const trimmed = token.trim();
      if (!trimmed) throw new RangeError("the bearer token is empty");
      if (!/^[\x21-\x7e]+$/.test(trimmed)) {
        throw new RangeError(
          "the bearer token has a character that is not printable ASCII; a header cannot carry it",
        );
      }
      this._token = trimmed;
    }
    this._definition = loadDefinition(protoPath);
    let credentials;
    const extra = { ...channelOptions };
    if (tls || tlsCa || tlsCert || tlsServerName) {
      credentials = grpc.credentials.createSsl(
        tlsCa ? readPem(tlsCa, "CA file") : null,
        tlsKey ? readPem(tlsKey, "client key") : null,
        tlsCert ? readPem(tlsCert, "client certificate") : null,
      );
      if (tlsServerName) extra["grpc.ssl_target_name_override"] = tlsServerName;
    } else {
      credentials = grpc.credentials.createInsecure();
    }
    const loaded = /** @type {any} */ (grpc.loadPackageDefinition(this._definition));
    const Registration = loaded.r3pm.v1.Registration;
    this._stub = new Registration(address, credentials, extra);
  }

  // Per-call metadata rather than call credentials: it works over plaintext too
  // (behind a service mesh), where gRPC refuses call credentials.
  _metadata() {
    const metadata = new grpc.Metadata();
    if (this._token) metadata.set("authorization", `Bearer ${this._token}`);
    return metadata;
  }

  _callOptions(deadlineMs) {
    const ms =
      deadlineMs === undefined ? this._deadlineMs : checkDeadline(deadlineMs, "options.deadlineMs");
    return ms ? { deadline: new Date(Date.now() + ms) } : {};
  }

  /** Header and checked points of one scan. */
  _prepare(cadId, points, options, where) {
    const opt = `${where}options`;
    if (typeof cadId !== "string" || !cadId)
      throw new TypeError(`${where}cadId must be a non-empty string, not ${describe(cadId)}`);
    if (options === null || typeof options !== "object" || Array.isArray(options)) {
      throw new TypeError(`${opt} must be an object, not ${describe(options)}`);
    }
    const {
      requestId = "",
      unit,
      expectedPoints,
      overloadRetries,
      chunkPoints = CHUNK_POINTS,
      allowNonFinite = false,
      deadlineMs,
      ...registration
    } = options;
    if (where && (overloadRetries !== undefined || deadlineMs !== undefined)) {
      throw new TypeError(
        `${opt}: overloadRetries and deadlineMs belong to register(); ` +
          "the deadline of a stream is registerStream's second argument",
      );
    }
    if (!Number.isInteger(chunkPoints) || chunkPoints < 1) {
      throw new RangeError(
        `${opt}.chunkPoints must be a positive integer, not ${describe(chunkPoints)}`,
      );
    }
    const header = {
      cadId,
      requestId: checkField(this._definition, STRING_FIELD, requestId, `${opt}.requestId`),
    };
    if (unit !== undefined)
      header.unit = enumName(this._definition, "LengthUnit", unit, `${opt}.unit`);
    if (expectedPoints !== undefined) {
      header.expectedPoints = checkField(
        this._definition,
        UINT64_FIELD,
        expectedPoints,
        `${opt}.expectedPoints`,
      );
    }
    header.options = checkMessage(
      this._definition,
      "RegistrationOptions",
      registration,
      opt,
      "besides requestId, unit, expectedPoints, overloadRetries, chunkPoints, allowNonFinite and deadlineMs",
    );
    const xyz = toFloat32(points, `${where}points`, allowNonFinite);
    return { chunks: scanChunks(header, xyz, chunkPoints), overloadRetries, deadlineMs };
  }

  /**
   * Registers one scan. A server at its in-flight limit answers RESOURCE_EXHAUSTED
   * with a retry pushback; the call is then sent again after that pause, up to
   * `overloadRetries` (3) times. Rejects with the gRPC error (error.code, e.g.
   * grpc.status.NOT_FOUND, and error.details), or with a TypeError/RangeError for
   * bad input, before anything is sent.
   * @param {string} cadId
   * @param {ArrayLike<number>[] | Float32Array | Float64Array} points
   * @param {RegisterOptions} [options]
   * @returns {Promise<RegistrationResult>}
   */
  async register(cadId, points, options = {}) {
    const { chunks, overloadRetries = 3, deadlineMs } = this._prepare(cadId, points, options, "");
    if (!Number.isInteger(overloadRetries) || overloadRetries < 0) {
      throw new RangeError(
        `options.overloadRetries must be a non-negative integer, not ${describe(overloadRetries)}`,
      );
    }
    checkDeadline(deadlineMs, "options.deadlineMs");
    for (let attempt = 0; ; ++attempt) {
      try {
        return await this._registerOnce(chunks, deadlineMs);
      } catch (error) {
        const pause = retryPushbackMs(error);
        if (attempt >= overloadRetries || pause === null) throw error;
        await new Promise((resolve) => setTimeout(resolve, pause));
      }
    }
  }

  _registerOnce(chunks, deadlineMs) {
    return new Promise((resolve, reject) => {
      const call = this._stub.Register(
        this._metadata(),
        this._callOptions(deadlineMs),
        (error, result) => (error ? reject(error) : resolve(result)),
      );
      const ended = watchEnd(call);
      writeAll(call, chunks, ended).then(
        (complete) => {
          if (complete) call.end();
        },
        (error) => {
          call.cancel();
          reject(error);
        },
      );
    });
  }

  /**
   * Registers many scans over one RegisterStream call; yields one result per
   * scan, in order. A scan the server cannot register gives a result with
   * `failure` set ({code, codeName, message}) and the stream goes on. A scan
   * with bad input is not sent: the stream is closed after the scans before it,
   * their results come, and then the iteration throws its TypeError/RangeError.
   * @param {Iterable<Scan> | AsyncIterable<Scan>} scans
   * @param {{deadlineMs?: number}} [options] the deadline of the whole stream
   * @returns {AsyncGenerator<RegistrationResult>}
   */
  async *registerStream(scans, options = {}) {
    if (
      scans === null ||
      typeof scans !== "object" ||
      (typeof scans[Symbol.iterator] !== "function" &&
        typeof scans[Symbol.asyncIterator] !== "function")
    ) {
      throw new TypeError(
        `scans must be an array or (async) iterable of {cadId, points, options}, not ${describe(scans)}`,
      );
    }
    const call = this._stub.RegisterStream(this._metadata(), this._callOptions(options.deadlineMs));
    const ended = watchEnd(call);
    let inputError = null;
    const writer = (async () => {
      try {
        let index = 0;
        for await (const scan of scans) {
          const where = `scans[${index}].`;
          if (scan === null || typeof scan !== "object")
            throw new TypeError(
              `scans[${index}] must be {cadId, points, options}, not ${describe(scan)}`,
            );
          const { chunks } = this._prepare(scan.cadId, scan.points, scan.options || {}, where);
          if (!(await writeAll(call, chunks, ended))) return;
          ++index;
        }
      } catch (error) {
        inputError = error;
      }
      if (!ended.done) call.end();
    })();
    try {
      for await (const result of call) yield result;
      await writer;
      if (inputError) throw inputError;
    } finally {
      if (!ended.done) call.cancel();
    }
  }

  /**
   * The CAD models this server can register against: {models: [{cadId, unit,
   * boundingBoxDiagonal, meshTriangles, sourceFile, symmetryRotations, turnedAxis}]}.
   * @param {{deadlineMs?: number}} [options]
   * @returns {Promise<{models: object[]}>}
   */
  listCadModels(options = {}) {
    return this._unary("ListCadModels", options);
  }

  /**
   * What the server runs: {modelVersion, weightsChecksum, architecture, build,
   * cadLibrary, limits}.
   * @param {{deadlineMs?: number}} [options]
   * @returns {Promise<object>}
   */
  serverInfo(options = {}) {
    return this._unary("GetServerInfo", options);
  }

  _unary(method, options) {
    return new Promise((resolve, reject) => {
      this._stub[method](
        {},
        this._metadata(),
        this._callOptions(options.deadlineMs),
        (error, reply) => (error ? reject(error) : resolve(reply)),
      );
    });
  }

  /** Closes the channel; calls in progress are cancelled. */
  close() {
    this._stub.close();
  }
}

const PLY_TYPES = {
  char: 1,
  int8: 1,
  uchar: 1,
  uint8: 1,
  short: 2,
  int16: 2,
  ushort: 2,
  uint16: 2,
  int: 4,
  int32: 4,
  uint: 4,
  uint32: 4,
  float: 4,
  float32: 4,
  double: 8,
  float64: 8,
};

function plyReader(view, type, little) {
  switch (type) {
    case "char":
    case "int8":
      return (o) => view.getInt8(o);
    case "uchar":
    case "uint8":
      return (o) => view.getUint8(o);
    case "short":
    case "int16":
      return (o) => view.getInt16(o, little);
    case "ushort":
    case "uint16":
      return (o) => view.getUint16(o, little);
    case "int":
    case "int32":
      return (o) => view.getInt32(o, little);
    case "uint":
    case "uint32":
      return (o) => view.getUint32(o, little);
    case "float":
    case "float32":
      return (o) => view.getFloat32(o, little);
    default:
      return (o) => view.getFloat64(o, little);
  }
}

/**
 * x, y, z of a PLY file (ascii or binary, the vertex element first, no list
 * properties in it) or of an .xyz/.txt file ("x y z ..." per line, commas
 * allowed, '#' comments), as a flat Float32Array.
 * @param {string} file
 * @returns {Float32Array}
 */
function readPoints(file) {
  const data = fs.readFileSync(file);
  if (data.subarray(0, 3).toString("latin1") !== "ply") {
    const values = [];
    for (const line of data.toString("utf8").split(/\r?\n/)) {
      const row = line.replace(/,/g, " ").trim().split(/\s+/);
      if (!row[0] || row[0].startsWith("#")) continue;
      if (row.length < 3) throw new Error(`${file}: line '${line}' has fewer than 3 values`);
      values.push(Number(row[0]), Number(row[1]), Number(row[2]));
    }
    return Float32Array.from(values);
  }
  const marker = data.indexOf("end_header");
  const bodyStart = marker < 0 ? -1 : data.indexOf("\n", marker) + 1;
  if (bodyStart <= 0) throw new Error(`${file}: PLY header without end_header`);
  let format = "ascii";
  let count = 0;
  let element = null;
  let first = null;
  const props = [];
  for (const line of data.subarray(0, bodyStart).toString("latin1").split(/\r?\n/)) {
    const words = line.trim().split(/\s+/);
    if (words[0] === "format") {
      format = words[1];
    } else if (words[0] === "element") {
      element = words[1];
      if (first === null) first = element;
      if (element === "vertex") count = Number(words[2]);
    } else if (words[0] === "property" && element === "vertex") {
      if (words[1] === "list")
        throw new Error(`${file}: list property in the vertex element is not supported`);
      if (!(words[1] in PLY_TYPES))
        throw new Error(`${file}: unknown PLY property type '${words[1]}'`);
      props.push({ type: words[1], name: words[2] });
    }
  }
  if (first !== "vertex") throw new Error(`${file}: the PLY file's first element is not 'vertex'`);
  const index = ["x", "y", "z"].map((axis) => props.findIndex((p) => p.name === axis));
  if (index.includes(-1)) throw new Error(`${file}: the vertex element lacks x, y or z`);
  const xyz = new Float32Array(count * 3);
  if (format === "ascii") {
    const lines = data.subarray(bodyStart).toString("latin1").split(/\r?\n/);
    if (lines.length < count)
      throw new Error(`${file}: ${count} vertices declared, ${lines.length} lines present`);
    for (let i = 0; i < count; ++i) {
      const row = lines[i].trim().split(/\s+/);
      for (let k = 0; k < 3; ++k) xyz[3 * i + k] = Number(row[index[k]]);
    }
    return xyz;
  }
  if (format !== "binary_little_endian" && format !== "binary_big_endian") {
    throw new Error(`${file}: PLY format ${format} is not supported`);
  }
  const view = new DataView(data.buffer, data.byteOffset, data.byteLength);
  const little = format === "binary_little_endian";
  const offsets = [];
  let size = 0;
  for (const p of props) {
    offsets.push(size);
    size += PLY_TYPES[p.type];
  }
  if (bodyStart + count * size > data.length)
    throw new Error(`${file}: truncated (${count} vertices declared)`);
  const readers = index.map((i) => plyReader(view, props[i].type, little));
  for (let i = 0; i < count; ++i) {
    const base = bodyStart + i * size;
    for (let k = 0; k < 3; ++k) xyz[3 * i + k] = readers[k](base + offsets[index[k]]);
  }
  return xyz;
}

module.exports = {
  Client,
  verdict,
  readPoints,
  retryPushbackMs,
  scanChunks,
  toFloat32,
  CHUNK_POINTS,
  status: grpc.status,
  PROTO_CANDIDATES,
};
