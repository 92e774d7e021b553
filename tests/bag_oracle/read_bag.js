#!/usr/bin/env node
// Reads an MCAP file with @mcap/core twice, the way other tools do, and prints a JSON
// account of it (what the bag tests check enclose's writer against):
//  - McapStreamReader over the whole file: every record, chunk CRCs validated, the
//    Data End record's data-section CRC compared with one computed here;
//  - McapIndexedReader through the summary and indexes (what Foxglove does), CRCs
//    validated, every message decoded with @foxglove/rosmsg2-serialization from the
//    schema text the file itself carries.
//
//   node read_bag.js FILE.mcap
//
// Output: {"stream": {"records": N, "messages": N, "data_crc_ok": bool},
//          "topics": {"/t": {"type", "count", "first": {...decoded, byte arrays as their length}}},
//          "statistics": {...}}
"use strict";
const fs = require("fs");
const { McapStreamReader, McapIndexedReader } = require("@mcap/core");
const { MessageReader } = require("@foxglove/rosmsg2-serialization");
const { parse } = require("@foxglove/rosmsg");
const { crc32 } = require("@foxglove/crc");

async function main() {
  const bytes = new Uint8Array(fs.readFileSync(process.argv[2]));
  const zstd = require("@foxglove/wasm-zstd");
  await zstd.isLoaded;
  const decompressHandlers = {
    zstd: (data, size) => zstd.decompress(data, Number(size)),
    lz4: (data, size) => Uint8Array.from(require("lz4js").decompress(data, Number(size))),
  };

  // 1. Streamed, record by record.
  const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true, includeChunks: true });
  stream.append(bytes);
  let records = 0, messages = 0, dataEnd;
  for (let r; (r = stream.nextRecord()); ) {
    ++records;
    if (r.type === "Message") ++messages;
    if (r.type === "DataEnd") dataEnd = r;
  }
  if (!stream.done()) throw new Error("the stream reader did not reach the end of the file");
  let dataCrcOk = false;
  if (dataEnd) {
    // The data section: from the magic to the Data End record, which the Footer's
    // summary_start follows (Data End is 1 + 8 + 4 bytes).
    const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
    const footerAt = bytes.length - 8 - (1 + 8 + 20);
    const summaryStart = Number(view.getBigUint64(footerAt + 9, true));
    const dataEndAt = summaryStart - 13;
    dataCrcOk = crc32(bytes.subarray(0, dataEndAt)) === dataEnd.dataSectionCrc;
  }

  // 2. Indexed, as a viewer reads it.
  const readable = {
    size: async () => BigInt(bytes.length),
    read: async (offset, size) => bytes.subarray(Number(offset), Number(offset + size)),
  };
  const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
  const decoders = new Map();
  const topics = {};
  for await (const m of reader.readMessages({ validateCrcs: true })) {
    const channel = reader.channelsById.get(m.channelId);
    const schema = reader.schemasById.get(channel.schemaId);
    if (!decoders.has(channel.id)) {
      const defs = parse(new TextDecoder().decode(schema.data), { ros2: true });
      decoders.set(channel.id, new MessageReader(defs));
    }
    const t = (topics[channel.topic] ??= { type: schema.name, count: 0 });
    const decoded = decoders.get(channel.id).readMessage(m.data);
    if (t.count === 0) t.first = decoded;
    ++t.count;
  }
  const stats = reader.statistics;
  console.log(JSON.stringify({
    stream: { records, messages, data_crc_ok: dataCrcOk },
    topics,
    statistics: stats ? { message_count: Number(stats.messageCount), chunk_count: stats.chunkCount } : null,
  }, (k, v) => (typeof v === "bigint" ? Number(v) : v instanceof Uint8Array ? { bytes: v.length } : v)));
}

main().catch((e) => {
  console.error(`read_bag.js: ${e.stack || e}`);
  process.exit(1);
});
