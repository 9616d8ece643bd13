#!/usr/bin/env node
"use strict";
// Registers one scan file with the r3pm service and prints the transform, the
// fitness and the verdict.
//   node example.js [--server HOST:PORT] [--cad ID] [SCAN.ply|SCAN.xyz]
// Defaults: localhost:50051, angle_bracket and the repository's sample scan. The
// bearer token, when the server wants one, comes from R3PM_TOKEN.
const path = require("node:path");
const { Client, readPoints, verdict, status } = require("./index.js");

function parseArgs(argv) {
  const args = {
    server: "localhost:50051",
    cad: "angle_bracket",
    scan: path.join(__dirname, "..", "..", "models", "samples", "angle_bracket_scan.ply"),
  };
  for (let i = 0; i < argv.length; ++i) {
    if (argv[i] === "--server" || argv[i] === "--cad") {
      if (i + 1 >= argv.length) throw new Error(`${argv[i]} needs a value`);
      args[argv[i].slice(2)] = argv[++i];
    } else if (argv[i].startsWith("-")) {
      throw new Error(`unknown option ${argv[i]}`);
    } else {
      args.scan = argv[i];
    }
  }
  return args;
}

const UNITS = {
  LENGTH_UNIT_MILLIMETRE: "mm",
  LENGTH_UNIT_CENTIMETRE: "cm",
  LENGTH_UNIT_METRE: "m",
  LENGTH_UNIT_INCH: "inch",
};

async function main() {
  const args = parseArgs(process.argv.slice(2));
  const client = new Client(args.server, {
    token: process.env.R3PM_TOKEN || undefined,
    deadlineMs: 60000,
  });
  try {
    const result = await client.register(args.cad, readPoints(args.scan));
    const m = result.transform.matrix;
    console.log(`transform (scan -> ${result.cadId}, ${UNITS[result.unit] || result.unit}):`);
    for (let row = 0; row < 4; ++row)
      console.log(
        "  " +
          m
            .slice(4 * row, 4 * row + 4)
            .map((v) => v.toFixed(6))
            .join(" "),
      );
    console.log(
      `fitness ${result.fitness.toFixed(4)}  inlier_rmse ${result.inlierRmse.toFixed(4)}  ` +
        `points ${result.pointsReceived}`,
    );
    const v = verdict(result);
    console.log(
      `verdict: ${v.status} (score ${v.score.toFixed(3)}, margin ${v.margin.toFixed(3)})`,
    );
  } finally {
    client.close();
  }
}

main().catch((error) => {
  const code = Object.keys(status).find((name) => status[name] === error.code);
  console.error(`error: ${code ? `${code}: ${error.details}` : error.message}`);
  process.exitCode = 1;
});
