// Opens one MCAP file with the npm stack Foxglove uses and prints what it read as JSON on stdout:
// @mcap/core (indexed reader, zstd/lz4 chunks) + @foxglove/rosmsg (ros2msg schema text) +
// @foxglove/rosmsg2-serialization (CDR). Usage: node check_bag.js FILE.mcap
"use strict";

const { McapIndexedReader } = require("@mcap/core");
const { FileHandleReadable } = require("@mcap/nodejs");
const { parse } = require("@foxglove/rosmsg");
const { MessageReader } = require("@foxglove/rosmsg2-serialization");
const zstd = require("@foxglove/wasm-zstd");
const lz4 = require("@foxglove/wasm-lz4");
const fs = require("node:fs/promises");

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

async function main() {
  const path = process.argv[2];
  await zstd.isLoaded;
  await lz4.isLoaded;
  const handle = await fs.open(path, "r");
  try {
    const reader = await McapIndexedReader.Initialize({
      readable: new FileHandleReadable(handle),
      decompressHandlers: {
        zstd: (data, size) => zstd.decompress(data, Number(size)),
        lz4: (data, size) => lz4(data, Number(size)),
      },
    });
    const readers = new Map();
    const channels = [];
    for (const channel of reader.channelsById.values()) {
      const schema = reader.schemasById.get(channel.schemaId);
      const entry = {
        topic: channel.topic,
        schemaName: schema ? schema.name : "",
        schemaEncoding: schema ? schema.encoding : "",
        messageEncoding: channel.messageEncoding,
        metadata: Object.fromEntries(channel.metadata),
        error: null,
      };
      try {
        if (!schema || schema.encoding !== "ros2msg" || channel.messageEncoding !== "cdr") {
          throw new Error("not cdr + ros2msg");
        }
        const definitions = parse(new TextDecoder().decode(schema.data), { ros2: true });
        readers.set(channel.id, new MessageReader(definitions));
      } catch (err) {
        entry.error = String(err && err.message ? err.message : err);
      }
      channels.push(entry);
    }
    const messages = [];
    for await (const message of reader.readMessages()) {
      const decoder = readers.get(message.channelId);
      if (!decoder) continue;
      messages.push({
        topic: reader.channelsById.get(message.channelId).topic,
        logTime: message.logTime.toString(),
        publishTime: message.publishTime.toString(),
        msg: plain(decoder.readMessage(message.data)),
      });
    }
    const metadataNames = [];
    for await (const record of reader.readMetadata()) metadataNames.push(record.name);
    const stats = reader.statistics;
    process.stdout.write(JSON.stringify({
      profile: reader.header.profile,
      library: reader.header.library,
      statistics: stats ? { messageCount: stats.messageCount.toString() } : null,
      channels,
      metadataNames,
      messages,
    }));
  } finally {
    await handle.close();
  }
}

main().catch((err) => {
  process.stderr.write(`check_bag.js: ${err && err.stack ? err.stack : err}\n`);
  process.exit(1);
});
