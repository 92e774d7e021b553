#!/usr/bin/env node
// Writes MCAP files the way the MCAP project's conformance suite does: a few base inputs,
// each written with every valid combination of the format's optional features, by
// @mcap/core's McapRecordBuilder (records, padded or not) and McapChunkBuilder (chunks
// and their message indexes), laid out here from the specification (mcap.dev/spec): the
// data section, Data End with its CRC, the summary section, summary offsets, the footer.
// Beside each FILE.mcap it writes FILE.json: the records a reader must find (every
// message in file order with its channel's topic, message encoding and schema, the
// attachments and metadata) and what a summary of them says.
//
//   node write_mcap_variants.js OUT_DIR
//
// Features (in file names, as the conformance suite names them): ch chunked, mx message
// index (with ch), chx chunk index (with ch), st statistics, rsh repeated schemas, rch
// repeated channels, ax attachment index, mdx metadata index, sum summary offsets (with a
// summary), pad padded records.
"use strict";
const fs = require("fs");
const path = require("path");
const { McapRecordBuilder, McapChunkBuilder, McapConstants } = require("@mcap/core");
const { crc32 } = require("@foxglove/crc");

const text = (s) => new TextEncoder().encode(s);

// The base inputs: what the file holds, whatever its features.
const BASES = {
  NoData: { schemas: [], channels: [], messages: [], attachments: [], metadata: [] },
  OneMessage: {
    schemas: [{ id: 1, name: "Example", encoding: "c", data: text("abc") }],
    channels: [{ id: 1, schemaId: 1, topic: "example", messageEncoding: "a", metadata: new Map([["foo", "bar"]]) }],
    messages: [{ channelId: 1, sequence: 10, logTime: 2n, publishTime: 1n, data: new Uint8Array([1, 2, 3]) }],
    attachments: [],
    metadata: [],
  },
  OneSchemalessMessage: {
    schemas: [],
    channels: [{ id: 1, schemaId: 0, topic: "example", messageEncoding: "a", metadata: new Map() }],
    messages: [{ channelId: 1, sequence: 10, logTime: 2n, publishTime: 1n, data: new Uint8Array([1, 2, 3]) }],
    attachments: [],
    metadata: [],
  },
  OneAttachment: {
    schemas: [],
    channels: [],
    messages: [],
    attachments: [{ name: "myFile", logTime: 2n, createTime: 1n, mediaType: "application/octet-stream", data: new Uint8Array([1, 2, 3]) }],
    metadata: [],
  },
  OneMetadata: {
    schemas: [],
    channels: [],
    messages: [],
    attachments: [],
    metadata: [{ name: "myMetadata", metadata: new Map([["foo", "bar"]]) }],
  },
  TenMessages: {
    schemas: [
      { id: 1, name: "Example", encoding: "c", data: text("abc") },
      { id: 2, name: "pkg/msg/Other", encoding: "ros2msg", data: text("int32 x\n") },
    ],
    channels: [
      { id: 1, schemaId: 1, topic: "example", messageEncoding: "a", metadata: new Map([["foo", "bar"]]) },
      { id: 2, schemaId: 2, topic: "/other", messageEncoding: "b", metadata: new Map() },
    ],
    messages: Array.from({ length: 10 }, (_, i) => ({
      channelId: 1 + (i % 2),
      sequence: i,
      logTime: BigInt(100 + 7 * i),
      publishTime: BigInt(99 + 7 * i),
      data: new Uint8Array([i, i + 1, i + 2, i + 3].slice(0, 1 + (i % 4))),
    })),
    attachments: [{ name: "calib.txt", logTime: 150n, createTime: 140n, mediaType: "text/plain", data: text("k1=0") }],
    metadata: [{ name: "robot", metadata: new Map([["name", "r1"]]) }],
  },
};

// Every valid combination: mx and chx need chunks; sum (summary offsets) needs something
// in the summary section to point at.
function variants() {
  const names = ["ch", "mx", "chx", "st", "rsh", "rch", "ax", "mdx", "sum", "pad"];
  const out = [];
  for (let mask = 0; mask < 1 << names.length; ++mask) {
    const f = new Set(names.filter((_, i) => mask & (1 << i)));
    if ((f.has("mx") || f.has("chx")) && !f.has("ch")) continue;
    const summary = ["chx", "st", "rsh", "rch", "ax", "mdx"].some((x) => f.has(x));
    if (f.has("sum") && !summary) continue;
    out.push(f);
  }
  return out;
}

function write(base, features) {
  const pad = features.has("pad");
  const b = new McapRecordBuilder({ padRecords: pad });
  b.writeMagic();
  b.writeHeader({ profile: "", library: "enclose conformance variants (@mcap/core)" });
  const chunkIndexes = [], attachmentIndexes = [], metadataIndexes = [];
  if (features.has("ch")) {
    // One chunk holding the schemas, channels and messages, then its message indexes.
    const chunk = new McapChunkBuilder({ useMessageIndex: features.has("mx") });
    for (const s of base.schemas) chunk.addSchema(s);
    for (const c of base.channels) chunk.addChannel(c);
    for (const m of base.messages) chunk.addMessage(m);
    if (base.schemas.length + base.channels.length + base.messages.length > 0) {
      const start = BigInt(b.length);
      const records = chunk.buffer;
      b.writeChunk({
        messageStartTime: chunk.messageStartTime,
        messageEndTime: chunk.messageEndTime,
        uncompressedSize: BigInt(records.byteLength),
        uncompressedCrc: crc32(records),
        compression: "",
        records,
      });
      const chunkLength = BigInt(b.length) - start;
      const indexStart = BigInt(b.length);
      const offsets = new Map();
      for (const index of chunk.indices) {
        offsets.set(index.channelId, BigInt(b.length));
        b.writeMessageIndex(index);
      }
      chunkIndexes.push({
        messageStartTime: chunk.messageStartTime,
        messageEndTime: chunk.messageEndTime,
        chunkStartOffset: start,
        chunkLength,
        messageIndexOffsets: offsets,
        messageIndexLength: BigInt(b.length) - indexStart,
        compression: "",
        compressedSize: BigInt(records.byteLength),
        uncompressedSize: BigInt(records.byteLength),
      });
    }
  } else {
    for (const s of base.schemas) b.writeSchema(s);
    for (const c of base.channels) b.writeChannel(c);
    for (const m of base.messages) b.writeMessage(m);
  }
  for (const a of base.attachments) {
    const offset = BigInt(b.length);
    b.writeAttachment(a);
    attachmentIndexes.push({
      offset,
      length: BigInt(b.length) - offset,
      logTime: a.logTime,
      createTime: a.createTime,
      dataSize: BigInt(a.data.byteLength),
      name: a.name,
      mediaType: a.mediaType,
    });
  }
  for (const m of base.metadata) {
    const offset = BigInt(b.length);
    b.writeMetadata(m);
    metadataIndexes.push({ offset, length: BigInt(b.length) - offset, name: m.name });
  }
  b.writeDataEnd({ dataSectionCrc: crc32(b.buffer) });

  // The summary section, group by group (each group a run of one opcode).
  const summaryStart = BigInt(b.length);
  const groups = [];
  const group = (opcode, fn) => {
    const start = BigInt(b.length);
    fn();
    if (BigInt(b.length) > start) groups.push({ groupOpcode: opcode, groupStart: start, groupLength: BigInt(b.length) - start });
  };
  const O = McapConstants.Opcode;
  if (features.has("rsh")) group(O.SCHEMA, () => base.schemas.forEach((s) => b.writeSchema(s)));
  if (features.has("rch")) group(O.CHANNEL, () => base.channels.forEach((c) => b.writeChannel(c)));
  if (features.has("st")) {
    const counts = new Map();
    for (const m of base.messages) counts.set(m.channelId, (counts.get(m.channelId) || 0n) + 1n);
    const times = base.messages.map((m) => m.logTime);
    group(O.STATISTICS, () =>
      b.writeStatistics({
        messageCount: BigInt(base.messages.length),
        schemaCount: base.schemas.length,
        channelCount: base.channels.length,
        attachmentCount: base.attachments.length,
        metadataCount: base.metadata.length,
        chunkCount: chunkIndexes.length,
        messageStartTime: times.length ? times.reduce((a, t) => (t < a ? t : a)) : 0n,
        messageEndTime: times.length ? times.reduce((a, t) => (t > a ? t : a)) : 0n,
        channelMessageCounts: counts,
      }),
    );
  }
  if (features.has("chx")) group(O.CHUNK_INDEX, () => chunkIndexes.forEach((c) => b.writeChunkIndex(c)));
  if (features.has("ax")) group(O.ATTACHMENT_INDEX, () => attachmentIndexes.forEach((a) => b.writeAttachmentIndex(a)));
  if (features.has("mdx")) group(O.METADATA_INDEX, () => metadataIndexes.forEach((m) => b.writeMetadataIndex(m)));
  const summaryOffsetStart = BigInt(b.length);
  if (features.has("sum")) groups.forEach((g) => b.writeSummaryOffset(g));
  const hasSummary = BigInt(b.length) > summaryStart;
  // The summary CRC covers the summary section and the footer up to its own CRC field.
  const footerStart = b.length;
  b.writeFooter({
    summaryStart: hasSummary ? summaryStart : 0n,
    summaryOffsetStart: features.has("sum") && groups.length ? summaryOffsetStart : 0n,
    summaryCrc: 0,
  });
  let bytes = b.buffer.slice();
  if (hasSummary) {
    const covered = bytes.subarray(Number(summaryStart), footerStart + 1 + 8 + 8 + 8);
    const view = new DataView(bytes.buffer, bytes.byteOffset + footerStart + 1 + 8 + 8 + 8, 4);
    view.setUint32(0, crc32(covered), true);
  }
  b.reset();
  b.writeMagic();
  return new Uint8Array([...bytes, ...b.buffer]);
}

function expected(base) {
  const channel = new Map(base.channels.map((c) => [c.id, c]));
  const schema = new Map(base.schemas.map((s) => [s.id, s]));
  const times = base.messages.map((m) => m.logTime);
  return {
    messages: base.messages.map((m) => ({
      topic: channel.get(m.channelId).topic,
      encoding: channel.get(m.channelId).messageEncoding,
      schema: schema.has(channel.get(m.channelId).schemaId) ? schema.get(channel.get(m.channelId).schemaId).name : "",
      log_time: Number(m.logTime),
      data: Array.from(m.data),
    })),
    attachments: base.attachments.length,
    metadata: base.metadata.length,
    start: times.length ? Number(times.reduce((a, t) => (t < a ? t : a))) : 0,
    end: times.length ? Number(times.reduce((a, t) => (t > a ? t : a))) : 0,
  };
}

function main() {
  const out = process.argv[2];
  fs.mkdirSync(out, { recursive: true });
  const order = ["ch", "mx", "chx", "st", "rsh", "rch", "ax", "mdx", "sum", "pad"];
  let n = 0;
  for (const [name, base] of Object.entries(BASES)) {
    for (const f of variants()) {
      const file = [name, ...order.filter((x) => f.has(x))].join("-");
      fs.writeFileSync(path.join(out, file + ".mcap"), write(base, f));
      fs.writeFileSync(path.join(out, file + ".json"), JSON.stringify(expected(base)));
      ++n;
    }
  }
  console.log(`wrote ${n} files in ${out}`);
}

main();
