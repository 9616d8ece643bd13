"use strict";
// Copies the service's .proto from the repository (../../proto) beside index.js,
// so that a packed r3pm-client (npm pack, run as "prepack") carries its own copy.
//   node copy-proto.js [PROTO_DIR]     PROTO_DIR: the folder holding r3pm/v1/ (default ../../proto)
const fs = require("node:fs");
const path = require("node:path");

const file = path.join("r3pm", "v1", "registration.proto");
const from = path.resolve(process.argv[2] || path.join(__dirname, "..", "..", "proto"), file);
const to = path.join(__dirname, "proto", file);
if (!fs.existsSync(from)) {
  if (fs.existsSync(to)) process.exit(0); // already copied (packing a copy of the package)
  console.error(`copy-proto: ${from} does not exist; pass the folder that holds r3pm/v1/`);
  process.exit(1);
}
fs.mkdirSync(path.dirname(to), { recursive: true });
fs.copyFileSync(from, to);
console.log(`copy-proto: ${from} -> ${to}`);
