// A Foxglove WebSocket client built from the protocol's own npm client (@foxglove/ws-protocol FoxgloveClient over
// the ws package, subprotocol foxglove.sdk.v1), decoding CDR with @foxglove/rosmsg + @foxglove/rosmsg2-serialization
// as Foxglove does. One scenario per run; prints one JSON object on stdout.
//
//   node client.js URL info
//   node client.js URL states '{"count": 20}'
//   node client.js URL publish '{"topic": "/fin/speed_cmd", "value": 150, "watch": "/fin/flight_condition"}'
//   node client.js URL param '{"name": "flight.speed", "value": -10, "type": "float64"}'
//   node client.js URL malformed
//   node client.js URL flood '{"count": 5000}'
//   node client.js URL playback '{"steps": [{"command": "pause"}, ...]}'
//   node client.js URL watch '{"seconds": 20}'
"use strict";

const { FoxgloveClient } = require("@foxglove/ws-protocol");
const { parse } = require("@foxglove/rosmsg");
const { MessageReader, MessageWriter } = require("@foxglove/rosmsg2-serialization");
const WebSocket = require("ws");

const SUBPROTOCOL = "foxglove.sdk.v1";

function plain(value) {
  if (typeof value === "bigint") return value.toString();
  if (ArrayBuffer.isView(value)) return Array.from(value, plain);
  if (Array.isArray(value)) return value.map(plain);
  if (value !== null && typeof value === "object") {
    const out = {};
    for (const [key, item] of Object.entries(value)) out[key] = plain(item);
    return out;
  }
  return value;
}

const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));

async function connect(url) {
  const ws = new WebSocket(url, [SUBPROTOCOL]);
  const client = new FoxgloveClient({ ws });
  const session = {
    ws, client, channels: new Map(), definitions: new Map(), serverInfo: null,
    statuses: [], times: [], parameterValues: [], errors: [], playback: [], messages: new Map(),
    handlers: new Map(), subscriptions: new Map(),
  };
  client.on("serverInfo", (info) => { session.serverInfo = info; });
  client.on("status", (status) => session.statuses.push(status));
  client.on("time", ({ timestamp }) => session.times.push(timestamp.toString()));
  client.on("parameterValues", (event) => session.parameterValues.push(plain(event)));
  client.on("error", (err) => session.errors.push(String(err && err.message ? err.message : err)));
  client.on("advertise", (channels) => {
    for (const channel of channels) {
      session.channels.set(channel.topic, channel);
      if (channel.encoding === "cdr" && channel.schemaEncoding === "ros2msg") {
        session.definitions.set(channel.topic, parse(channel.schema, { ros2: true }));
      }
    }
  });
  client.on("message", ({ subscriptionId, data }) => {
    const topic = session.subscriptions.get(subscriptionId);
    const reader = session.handlers.get(topic);
    const decoded = reader.readMessage(new Uint8Array(data.buffer, data.byteOffset, data.byteLength));
    session.messages.get(topic).push(plain(decoded));
  });
  // PlaybackState (binary opcode 5) is not in ws-protocol 0.8's client: read from the socket itself
  ws.on("message", (raw, isBinary) => {
    const data = Buffer.from(raw instanceof ArrayBuffer ? new Uint8Array(raw) : raw); // binaryType "arraybuffer"
    if (isBinary && data[0] === 5) {
      const view = new DataView(data.buffer, data.byteOffset + 1);
      const idLength = view.getUint32(14, true);
      session.playback.push({
        status: view.getUint8(0), currentTime: view.getBigUint64(1, true).toString(),
        speed: view.getFloat32(9, true), didSeek: view.getUint8(13) !== 0,
        requestId: data.subarray(19, 19 + idLength).toString(),
      });
    }
  });
  await new Promise((resolve, reject) => {
    ws.once("open", resolve);
    ws.once("error", reject);
  });
  await waitFor(() => session.serverInfo !== null && session.channels.size > 0, 5000, "serverInfo and channels");
  return session;
}

async function waitFor(predicate, timeoutMs, what) {
  const deadline = Date.now() + timeoutMs;
  while (!predicate()) {
    if (Date.now() > deadline) throw new Error(`timed out after ${timeoutMs} ms waiting for ${what}`);
    await sleep(10);
  }
}

function subscribe(session, topic) {
  const channel = session.channels.get(topic);
  if (!channel) throw new Error(`no channel ${topic}`);
  session.handlers.set(topic, new MessageReader(session.definitions.get(topic)));
  session.messages.set(topic, []);
  session.subscriptions.set(session.client.subscribe(channel.id), topic);
  return session.messages.get(topic);
}

// The Publish panel's way: the topic's type from the server's own channel, CDR from its definition.
function advertise(session, topic, options = {}) {
  const channel = session.channels.get(topic);
  const schemaName = options.schemaName ?? channel.schemaName;
  const id = session.client.advertise({ topic, encoding: options.encoding ?? "cdr", schemaName });
  const writer = channel && session.definitions.get(topic) ? new MessageWriter(session.definitions.get(topic)) : null;
  return { id, send: (message) => session.client.sendMessage(id, writer.writeMessage(message)) };
}

function summary(session) {
  return {
    statuses: session.statuses.map((s) => ({ level: s.level, message: s.message })),
    errors: session.errors, times: session.times.slice(-5), timeCount: session.times.length,
  };
}

const scenarios = {
  async info(session) {
    return {
      subprotocol: session.ws.protocol, name: session.serverInfo.name,
      capabilities: session.serverInfo.capabilities, supportedEncodings: session.serverInfo.supportedEncodings,
      channels: [...session.channels.values()].map((c) => ({
        topic: c.topic, encoding: c.encoding, schemaName: c.schemaName, schemaEncoding: c.schemaEncoding,
        schema: c.schema, parsed: session.definitions.has(c.topic),
      })),
    };
  },

  async states(session, { count = 20, topics }) {
    const wanted = topics ?? ["/fin/joint_states", "/fin/hinge_moment", "/fin/flight_condition",
      "/fin/actuator/joint_states", "/diagnostics", "/fin/markers", "/robot_description"];
    const received = Object.fromEntries(wanted.map((topic) => [topic, subscribe(session, topic)]));
    await waitFor(() => received["/fin/joint_states"].length >= count && wanted.every((t) => received[t].length > 0),
      15000, `${count} states and a message on each topic`);
    await sleep(200);
    const out = {};
    for (const [topic, messages] of Object.entries(received)) {
      out[topic] = { count: messages.length, first: messages[0], last: messages[messages.length - 1] };
    }
    return { topics: out, ...summary(session) };
  },

  async publish(session, { topic, value, watch, field = "x", count = 1 }) {
    const watched = subscribe(session, watch);
    await waitFor(() => watched.length > 0, 5000, `a message on ${watch}`);
    const publication = advertise(session, topic);
    await sleep(300); // the advertisement reaches the server first
    const sent = Date.now();
    for (let i = 0; i < count; i++) publication.send({ data: value });
    await waitFor(() => watched.length > 0 && watched[watched.length - 1].vector[field] === value, 5000,
      `${watch}.vector.${field} = ${value}`);
    return { followedMs: Date.now() - sent, last: watched[watched.length - 1], ...summary(session) };
  },

  async param(session, { name, value, type, waitMs = 1500 }) {
    session.client.getParameters([name], "before");
    await waitFor(() => session.parameterValues.some((p) => p.id === "before"), 5000, "getParameters");
    session.client.subscribeParameterUpdates([name]);
    session.client.setParameters([{ name, value, ...(type ? { type } : {}) }], "set");
    await waitFor(() => session.parameterValues.some((p) => p.id === "set"), 5000, "the setParameters answer");
    await sleep(waitMs);
    session.client.getParameters([name], "after");
    await waitFor(() => session.parameterValues.some((p) => p.id === "after"), 5000, "getParameters after");
    return { parameterValues: session.parameterValues, ...summary(session) };
  },

  async malformed(session) {
    const states = subscribe(session, "/fin/joint_states");
    await waitFor(() => states.length > 0, 5000, "a state");
    const ws = session.ws;
    ws.send("this is not JSON");
    ws.send(JSON.stringify({ op: "noSuchOperation" }));
    ws.send(JSON.stringify({ op: "subscribe", subscriptions: "not a list" }));
    ws.send(Buffer.from([0x7f, 1, 2, 3])); // unknown binary opcode
    ws.send(Buffer.from([0x01, 0x05])); // message data cut inside its channel id
    session.client.sendMessage(4242, new Uint8Array([0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0x59, 0x40])); // never advertised
    advertise(session, "/fin/no_such_command", { schemaName: "std_msgs/msg/Float64" });
    const json = advertise(session, "/fin/speed_cmd", { encoding: "json" });
    const wrongType = advertise(session, "/fin/offset_cmd", { schemaName: "std_msgs/msg/String" });
    const speed = advertise(session, "/fin/speed_cmd");
    await sleep(300);
    session.client.sendMessage(json.id, new TextEncoder().encode(JSON.stringify({ data: 2000.0 })));
    session.client.sendMessage(wrongType.id, new Uint8Array([0, 1, 0, 0, 4, 0, 0, 0, 0x61, 0x62, 0x63, 0]));
    session.client.sendMessage(speed.id, new Uint8Array([0, 1, 0, 0, 0, 0])); // a Float64 cut short
    session.client.sendMessage(speed.id, new Uint8Array([]));
    await sleep(1000);
    const before = states.length;
    await waitFor(() => states.length > before + 20, 5000, "states after the malformed messages");
    return { statesAfter: states.length - before, ...summary(session) };
  },

  async watch(session, { seconds = 10, topics }) {
    // a Foxglove window left open: subscribed to every channel (or those named), decoding all it receives
    const wanted = topics ?? [...session.channels.keys()];
    const received = Object.fromEntries(wanted.map((topic) => [topic, subscribe(session, topic)]));
    await sleep(seconds * 1000);
    return { counts: Object.fromEntries(Object.entries(received).map(([t, m]) => [t, m.length])), ...summary(session) };
  },

  async flood(session, { count = 5000, value = 300.0 }) {
    const speed = advertise(session, "/fin/speed_cmd");
    await sleep(300);
    const started = Date.now();
    for (let i = 0; i < count; i++) speed.send({ data: value }); // one speed: what costs is the messages, not changes
    const sentMs = Date.now() - started;
    await sleep(1500);
    return { sent: count, sentMs, ...summary(session) };
  },

  async playback(session, { steps, topic = "/fin/joint_states" }) {
    const states = subscribe(session, topic);
    const results = [];
    for (const [i, step] of steps.entries()) {
      const id = `step${i}`;
      const payload = Buffer.alloc(1 + 1 + 4 + 1 + 8 + 4 + id.length);
      payload.writeUInt8(3, 0); // PlaybackControlRequest
      payload.writeUInt8(step.command === "pause" ? 1 : 0, 1);
      payload.writeFloatLE(step.speed ?? 1.0, 2);
      payload.writeUInt8(step.seek !== undefined ? 1 : 0, 6);
      payload.writeBigUInt64LE(BigInt(step.seek ?? 0), 7);
      payload.writeUInt32LE(id.length, 15);
      payload.write(id, 19);
      session.ws.send(payload);
      await waitFor(() => session.playback.some((p) => p.requestId === id), 5000, `the answer to ${id}`);
      await sleep(100); // what was on its way before the answer has arrived
      const countBefore = states.length;
      await sleep(step.waitMs ?? 500);
      const received = states.slice(countBefore);
      const stamps = received.map((m) => BigInt(m.header.stamp.sec) * 1000000000n + BigInt(m.header.stamp.nanosec));
      results.push({
        step, state: session.playback.find((p) => p.requestId === id), received: received.length,
        firstStamp: stamps.length ? stamps[0].toString() : null, lastStamp: stamps.length ? stamps[stamps.length - 1].toString() : null,
      });
    }
    return { results, times: session.times.slice(-3), ...summary(session) };
  },
};

async function main() {
  const [url, name, argument] = process.argv.slice(2);
  const session = await connect(url);
  try {
    const result = await scenarios[name](session, argument ? JSON.parse(argument) : {});
    process.stdout.write(JSON.stringify(result) + "\n");
  } finally {
    session.client.close();
  }
}

main().then(
  () => process.exit(0),
  (err) => {
    process.stderr.write(`${err && err.stack ? err.stack : err}\n`);
    process.exit(1);
  },
);
