// An MCAP file written by Foxglove's own writer (@mcap/core), for binpick's reader to read:
// zstd chunks of about 1 kB with message indexes, statistics, summary offsets, an attachment and
// a metadata record; 60 messages on three channels (JSON, CDR-like bytes, and no schema).
// Prints the messages it wrote as JSON (channel topic, log time, data in base64).
// Usage: node write_mcap.mjs OUT.mcap
import { open } from "node:fs/promises";
import { McapWriter } from "@mcap/core";
import * as zstd from "@foxglove/wasm-zstd";

await zstd.isLoaded;
const file = await open(process.argv[2], "w");
let position = 0n;
const writable = {
  position: () => position,
  write: async (buffer) => {
    await file.write(buffer);
    position += BigInt(buffer.byteLength);
  },
};
const writer = new McapWriter({
  writable,
  chunkSize: 1024,
  compressChunk: (data) => ({ compression: "zstd", compressedData: zstd.compress(data, 3) }),
});
const enc = new TextEncoder();
await writer.start({ profile: "", library: "@mcap/core" });
const json = await writer.registerSchema({ name: "test.Point", encoding: "jsonschema",
                                           data: enc.encode('{"type":"object"}') });
const ros = await writer.registerSchema({ name: "std_msgs/msg/String", encoding: "ros2msg",
                                          data: enc.encode("string data") });
const topics = ["/points", "/chatter", "/raw"];
const channels = [
  await writer.registerChannel({ topic: topics[0], schemaId: json, messageEncoding: "json",
                                 metadata: new Map([["unit", "m"]]) }),
  await writer.registerChannel({ topic: topics[1], schemaId: ros, messageEncoding: "cdr",
                                 metadata: new Map() }),
  await writer.registerChannel({ topic: topics[2], schemaId: 0, messageEncoding: "raw",
                                 metadata: new Map() }),
];
const written = [];
for (let i = 0; i < 60; i++) {
  const k = i % 3;
  const data = k === 0 ? enc.encode(JSON.stringify({ x: i, y: -i / 2 }))
             : k === 1 ? new Uint8Array([0, 1, 0, 0, 6, 0, 0, 0, 104, 101, 108, 108, 111, 0])
             : Uint8Array.from({ length: 50 + i }, (_, j) => (i * 31 + j * 7) & 255);
  const logTime = 1_700_000_000_000_000_000n + BigInt(i) * 1_000_000n;
  await writer.addMessage({ channelId: channels[k], sequence: i, logTime, publishTime: logTime, data });
  written.push({ topic: topics[k], log_time: logTime.toString(), data: Buffer.from(data).toString("base64") });
}
await writer.addAttachment({ name: "notes.txt", mediaType: "text/plain", logTime: 1n, createTime: 1n,
                             data: enc.encode("an attachment") });
await writer.addMetadata({ name: "cell", metadata: new Map([["site", "lab"]]) });
await writer.end();
await file.close();
console.log(JSON.stringify(written));
