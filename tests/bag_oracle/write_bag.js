#!/usr/bin/env node
// Writes a ROS 2 bag from a JSON spec with libraries that share no code with enclose:
// @mcap/core (the MCAP container, its chunks, indexes, CRCs), @foxglove/rosmsg2-serialization
// (CDR) with @foxglove/rosmsg-msgs-common's message definitions, @foxglove/wasm-zstd and
// lz4js (chunk compression). The bag tests read what this writes.
//
//   node write_bag.js SPEC.json
//
// SPEC: {
//   "out": "bag.mcap" (MCAP) or "bag.sql" (SQL for `sqlite3 bag.db3 < bag.sql`: rosbag2's
//          sqlite3 storage schema, the CDR blobs as hex literals),
//   "compression": "" | "zstd" | "lz4", "chunked": true, "summary": true, "chunk_size": N,
//   "distro": "ros2humble",
//   "messages": [{"topic", "type": "sensor_msgs/msg/Image", "log_time": "ns as a string",
//                 "msg": {... the message's fields ...}, "data_file": "path of msg.data's bytes"}
//                or {"topic", "type", "log_time", "encoding": "json", "schema_encoding":
//                 "jsonschema", "schema_text", "text": the message's bytes as text}]
// }
"use strict";
const fs = require("fs");
const { McapWriter, TempBuffer } = require("@mcap/core");
const { MessageWriter } = require("@foxglove/rosmsg2-serialization");
const definitions = require("@foxglove/rosmsg-msgs-common");

function ros2msgText(root, all) {
  // The schema text rosbag2 writes (ros2msg): the type's fields, then each dependency.
  const seen = new Set();
  const lines = [];
  const emit = (def, header) => {
    if (header) lines.push("=".repeat(80), `MSG: ${def.name}`);
    for (const f of def.definitions) {
      if (f.isConstant) continue;
      const suffix = f.isArray ? (f.arrayLength !== undefined ? `[${f.arrayLength}]` : "[]") : "";
      lines.push(`${f.type}${suffix} ${f.name}`);
    }
  };
  const visit = (def) => {
    for (const f of def.definitions) {
      if (f.isComplex && !seen.has(f.type) && all[f.type]) {
        seen.add(f.type);
        emit(all[f.type], true);
        visit(all[f.type]);
      }
    }
  };
  emit(root, false);
  visit(root);
  return lines.join("\n") + "\n";
}

async function main() {
  const spec = JSON.parse(fs.readFileSync(process.argv[2], "utf8"));
  const defs = definitions[spec.distro || "ros2humble"];
  const types = new Map();  // type -> {writer, schemaText}
  const typeInfo = (type) => {
    if (!types.has(type)) {
      const key = type.replace("/msg/", "/");
      const root = defs[key];
      if (!root) throw new Error(`no definition for ${type}`);
      const writer = new MessageWriter([root, ...Object.values(defs).filter((d) => d !== root)]);
      types.set(type, { writer, schemaText: ros2msgText(root, defs) });
    }
    return types.get(type);
  };
  const encoded = spec.messages.map((m) => {
    // A message of another encoding ("json", ...): its text as it is, on a channel of
    // that encoding with a schema of `schema_encoding` (readers list it, decode no CDR).
    if (m.encoding) return { ...m, bytes: new TextEncoder().encode(m.text) };
    const msg = m.msg;
    if (m.data_file) msg.data = new Uint8Array(fs.readFileSync(m.data_file));
    const info = typeInfo(m.type);
    return { ...m, bytes: info.writer.writeMessage(msg) };
  });

  if (spec.out.endsWith(".sql")) {
    const topics = [...new Map(encoded.map((m) => [m.topic, m.type])).entries()];
    const sql = [
      "BEGIN;",
      "CREATE TABLE schema(schema_version INTEGER PRIMARY KEY,ros_distro TEXT NOT NULL);",
      "INSERT INTO schema VALUES(3,'humble');",
      "CREATE TABLE topics(id INTEGER PRIMARY KEY,name TEXT NOT NULL,type TEXT NOT NULL," +
        "serialization_format TEXT NOT NULL,offered_qos_profiles TEXT NOT NULL);",
      "CREATE TABLE messages(id INTEGER PRIMARY KEY,topic_id INTEGER NOT NULL,timestamp INTEGER NOT NULL," +
        "data BLOB NOT NULL);",
      "CREATE INDEX timestamp_idx ON messages (timestamp ASC);",
    ];
    topics.forEach(([name, type], i) => sql.push(`INSERT INTO topics VALUES(${i + 1},'${name}','${type}','cdr','');`));
    encoded.forEach((m, i) => {
      const topicId = topics.findIndex(([name]) => name === m.topic) + 1;
      sql.push(`INSERT INTO messages VALUES(${i + 1},${topicId},${m.log_time},X'${Buffer.from(m.bytes).toString("hex")}');`);
    });
    sql.push("COMMIT;");
    fs.writeFileSync(spec.out, sql.join("\n") + "\n");
    return;
  }

  let compressChunk;
  if (spec.compression === "zstd") {
    const zstd = require("@foxglove/wasm-zstd");
    await zstd.isLoaded;
    compressChunk = (data) => ({ compression: "zstd", compressedData: zstd.compress(data, 3) });
  } else if (spec.compression === "lz4") {
    const lz4 = require("lz4js");
    compressChunk = (data) => ({ compression: "lz4", compressedData: Uint8Array.from(lz4.compress(data)) });
  }
  const summary = spec.summary !== false;
  const buffer = new TempBuffer();
  const writer = new McapWriter({
    writable: buffer,
    useChunks: spec.chunked !== false,
    chunkSize: spec.chunk_size || 1024 * 1024,
    compressChunk,
    useStatistics: summary,
    useSummaryOffsets: summary,
    useChunkIndex: summary,
    useMessageIndex: summary,
    repeatSchemas: summary,
    repeatChannels: summary,
    useAttachmentIndex: summary,
    useMetadataIndex: summary,
  });
  await writer.start({ profile: "ros2", library: "enclose bag oracle (@mcap/core)" });
  const channels = new Map();
  for (const m of encoded) {
    if (!channels.has(m.topic) && m.encoding) {
      const schemaId = await writer.registerSchema({
        name: m.type,
        encoding: m.schema_encoding,
        data: new TextEncoder().encode(m.schema_text || ""),
      });
      channels.set(m.topic, await writer.registerChannel({
        topic: m.topic,
        schemaId,
        messageEncoding: m.encoding,
        metadata: new Map(),
      }));
    }
    if (!channels.has(m.topic)) {
      const info = typeInfo(m.type);
      const schemaId = await writer.registerSchema({
        name: m.type,
        encoding: "ros2msg",
        data: new TextEncoder().encode(info.schemaText),
      });
      channels.set(m.topic, await writer.registerChannel({
        topic: m.topic,
        schemaId,
        messageEncoding: "cdr",
        metadata: new Map([["offered_qos_profiles", ""]]),
      }));
    }
    const t = BigInt(m.log_time);
    await writer.addMessage({ channelId: channels.get(m.topic), sequence: 0, logTime: t, publishTime: t, data: m.bytes });
  }
  await writer.end();
  fs.writeFileSync(spec.out, buffer.get());
}

main().catch((e) => {
  console.error(`write_bag.js: ${e.stack || e}`);
  process.exit(1);
});
