// A Foxglove WebSocket client for rigsim's tests, on Foxglove's own client library
// (@foxglove/ws-protocol). It connects to a node's `--foxglove` server (retrying until the
// server is up), subscribes to every channel the server advertises, decodes every message
// with the schema the channel advertised (ros2msg + CDR with @foxglove/rosmsg and
// @foxglove/rosmsg2-serialization; JSON checked against its JSON Schema), and when the
// server goes away (or after --seconds) prints one JSON summary per channel on stdout.
//
// Usage: node foxglove_peer.cjs --url ws://127.0.0.1:8765 [--seconds S] [--stall S]
//   --stall S: after subscribing, read nothing for S seconds (a stalled client), then go on.
//   --ready FILE: write FILE once subscribed to the first channels advertised (a test then
//   starts the data, so that no message comes before the subscriptions).
"use strict";

const { FoxgloveClient } = require("@foxglove/ws-protocol");
const { parse } = require("@foxglove/rosmsg");
const { MessageReader } = require("@foxglove/rosmsg2-serialization");
const WebSocket = require("ws");
const fs = require("fs");

function arg(name, dflt) {
  const i = process.argv.indexOf(name);
  return i >= 0 && i + 1 < process.argv.length ? process.argv[i + 1] : dflt;
}

const url = arg("--url", "ws://127.0.0.1:8765");
const seconds = Number(arg("--seconds", "60"));
const stallS = Number(arg("--stall", "0"));
const readyFile = arg("--ready", null);
const started = Date.now();
const channels = new Map(); // channel id -> state
const bySubscription = new Map(); // subscription id -> channel state
let connectedAt = null;
let serverName = null;
let done = false;

// A JSON value against the subset of JSON Schema the server's helper channels use.
function checkJson(schema, v, path) {
  const t = schema.type;
  const ok =
    (t === "object" && v !== null && typeof v === "object" && !Array.isArray(v)) ||
    (t === "array" && Array.isArray(v)) ||
    (t === "number" && typeof v === "number") ||
    (t === "integer" && Number.isInteger(v)) ||
    (t === "string" && typeof v === "string") ||
    t === undefined;
  if (!ok) {
    throw new Error(`${path}: ${JSON.stringify(v)} is not of type ${t}`);
  }
  if (t === "object") {
    for (const k of schema.required || []) {
      if (!(k in v)) throw new Error(`${path}: required key ${k} missing`);
    }
    for (const [k, s] of Object.entries(schema.properties || {})) {
      if (k in v) checkJson(s, v[k], `${path}.${k}`);
    }
  }
  if (t === "array" && schema.items) {
    v.forEach((x, i) => checkJson(schema.items, x, `${path}[${i}]`));
  }
}

// A message for the summary: arrays as their lengths, big integers as numbers.
function brief(m) {
  if (typeof m === "bigint") return Number(m);
  if (Array.isArray(m) || ArrayBuffer.isView(m)) return { length: m.length };
  if (m !== null && typeof m === "object") {
    const o = {};
    for (const [k, v] of Object.entries(m)) o[k] = brief(v);
    return o;
  }
  return m;
}

function decoderOf(ch) {
  if (ch.encoding === "cdr" && ch.schemaEncoding === "ros2msg") {
    const reader = new MessageReader(parse(ch.schema, { ros2: true }));
    return (data) => reader.readMessage(data);
  }
  if (ch.encoding === "json" && ch.schemaEncoding === "jsonschema") {
    const schema = JSON.parse(ch.schema);
    const text = new TextDecoder();
    return (data) => {
      const v = JSON.parse(text.decode(data));
      checkJson(schema, v, ch.topic);
      return v;
    };
  }
  throw new Error(`no decoder for ${ch.encoding} / ${ch.schemaEncoding}`);
}

function finish(reason) {
  if (done) return;
  done = true;
  const out = {
    reason,
    server: serverName,
    connected_after_ms: connectedAt === null ? null : connectedAt - started,
    stalled_ms: stalledMs,
    channels: {},
  };
  for (const c of channels.values()) {
    out.channels[c.topic] = {
      encoding: c.encoding,
      schema_name: c.schemaName,
      schema_encoding: c.schemaEncoding,
      count: c.count,
      decode_errors: c.errors.length,
      errors: c.errors.slice(0, 3),
      blocks: c.blocks,
      last: c.last,
      first: c.first,
      // the longest time between two of its messages (a stalled client's stall shows here)
      max_gap_ms: c.maxGapMs,
    };
  }
  process.stdout.write(JSON.stringify(out) + "\n");
  process.exit(0);
}

// The Foxglove SDK names the protocol version 1 of this client `foxglove.sdk.v1` (it was
// `foxglove.websocket.v1`, the client's SUPPORTED_SUBPROTOCOL, before the SDK); both are
// offered, the server picks the one it speaks.
const SUBPROTOCOLS = ["foxglove.sdk.v1", FoxgloveClient.SUPPORTED_SUBPROTOCOL];

function connect() {
  const ws = new WebSocket(url, SUBPROTOCOLS);
  let opened = false;
  ws.on("error", () => {
    if (!opened) {
      // the server is not up yet: try again
      if (Date.now() - started > 30000) finish("no server");
      else setTimeout(connect, 100);
    }
  });
  ws.on("open", () => {
    opened = true;
    connectedAt = Date.now();
  });
  const client = new FoxgloveClient({ ws });
  client.on("serverInfo", (info) => {
    serverName = info.name;
  });
  client.on("advertise", (list) => {
    for (const ch of list) {
      const state = {
        topic: ch.topic,
        encoding: ch.encoding,
        schemaName: ch.schemaName,
        schemaEncoding: ch.schemaEncoding,
        count: 0,
        errors: [],
        blocks: [],
        first: null,
        last: null,
        decode: null,
        lastAt: null,
        maxGapMs: 0,
      };
      try {
        state.decode = decoderOf(ch);
      } catch (e) {
        state.errors.push(`schema: ${e.message}`);
      }
      channels.set(ch.id, state);
      bySubscription.set(client.subscribe(ch.id), state);
    }
    if (readyFile && !fs.existsSync(readyFile)) fs.writeFileSync(readyFile, "subscribed\n");
  });
  client.on("message", (ev) => {
    const c = bySubscription.get(ev.subscriptionId);
    if (!c) return;
    c.count += 1;
    if (stallS > 0 && !stalled) {
      // a frozen client, once its subscriptions are live (their first message is here):
      // this thread reads nothing for stallS seconds (it sleeps; the socket's buffers fill),
      // and the server must neither wait for it nor slow down
      stalled = true;
      setTimeout(() => {
        const t = Date.now();
        Atomics.wait(new Int32Array(new SharedArrayBuffer(4)), 0, 0, stallS * 1000);
        stalledMs = Date.now() - t;
      }, 300);
    }
    const now = Date.now();
    if (c.lastAt !== null) c.maxGapMs = Math.max(c.maxGapMs, now - c.lastAt);
    c.lastAt = now;
    if (!c.decode) return;
    try {
      const data = new Uint8Array(ev.data.buffer, ev.data.byteOffset, ev.data.byteLength);
      const m = c.decode(data);
      if (m.samples !== undefined && m.first_sample_index !== undefined) {
        let sum = 0;
        for (const v of m.samples) sum += v;
        c.blocks.push([Number(m.first_sample_index), m.samples.length, sum]);
      } else if (m.pulse_sample_positions !== undefined) {
        c.blocks.push([Number(m.first_sample_index), m.pulse_sample_positions.length, 0]);
      }
      const b = brief(m);
      if (c.first === null) c.first = b;
      c.last = b;
    } catch (e) {
      if (c.errors.length < 10) c.errors.push(e.message);
    }
  });
  client.on("close", () => {
    if (opened) finish("closed by the server");
  });
}

let stalled = false;
let stalledMs = 0;
setTimeout(() => finish("time is up"), seconds * 1000);
connect();
