// An independent reader of binpick's MCAP exports: Foxglove's own MCAP library (@mcap/core)
// reads the file twice, as a stream with every CRC checked and through its index (summary,
// chunk indexes, message indexes), and the two readings must agree. Prints what it read as
// JSON for the test to compare with the store: schemas, channels, message counts by topic, the
// /trial messages, per PointCloud / RawImage message the size of its decoded data, and each
// message of a Foxglove schema validated against Foxglove's own JSON Schema of it
// (@foxglove/schemas, by ajv).
// Usage: node read_mcap.mjs FILE.mcap
import { readFile } from "node:fs/promises";
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import * as zstd from "@foxglove/wasm-zstd";
import { createRequire } from "node:module";

// Foxglove's own JSON Schemas of its well-known messages (@foxglove/schemas), to validate each
// message of a channel of such a schema
const require = createRequire(import.meta.url);
const foxgloveSchemas = require("@foxglove/schemas/jsonschema");
const AjvModule = require("ajv");
const Ajv = AjvModule.default ?? AjvModule;
const ajv = new Ajv({ strict: false, allErrors: true });
const validators = new Map();
function validatorOf(name) {
  if (!validators.has(name)) {
    const schema = foxgloveSchemas[name.replace(/^foxglove\./, "")];
    validators.set(name, schema ? ajv.compile(schema) : null);
  }
  return validators.get(name);
}

await zstd.isLoaded;
const decompressHandlers = {
  zstd: (buffer, decompressedSize) => zstd.decompress(buffer, Number(decompressedSize)),
};
const bytes = new Uint8Array(await readFile(process.argv[2]));
const text = new TextDecoder();

// 1. the stream reader: every record in file order, CRCs validated
const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
stream.append(bytes);
const streamed = [];
let footer = false;
for (let r; (r = stream.nextRecord()); ) {
  if (r.type === "Message") streamed.push(r);
  if (r.type === "Footer") footer = true;
}
if (!footer || !stream.done()) throw new Error("the stream reader did not reach the footer");

// 2. the indexed reader: the summary and the indexes
const readable = {
  size: async () => BigInt(bytes.length),
  read: async (offset, size) => bytes.subarray(Number(offset), Number(offset + size)),
};
const indexed = await McapIndexedReader.Initialize({ readable, decompressHandlers });
const out = {
  library: indexed.header.library,
  schemas: {},
  channels: {},
  counts: {},
  chunks: indexed.chunkIndexes.length,
  statistics_messages: Number(indexed.statistics?.messageCount ?? -1),
  trials: [],
  clouds: [],
  images: [],
  scene_entities: {},
  replay_times: [],
  validated: {},
  invalid: [],
};
for (const [id, s] of indexed.schemasById) out.schemas[id] = { name: s.name, encoding: s.encoding };
for (const [id, c] of indexed.channelsById) {
  out.channels[c.topic] = { schema: indexed.schemasById.get(c.schemaId)?.name ?? null,
                            encoding: c.messageEncoding };
}
let n = 0;
let lastTime = -1n;
for await (const m of indexed.readMessages({ validateCrcs: true })) {
  const s = streamed[n++];
  if (!s || s.channelId !== m.channelId || s.logTime !== m.logTime ||
      Buffer.compare(Buffer.from(s.data), Buffer.from(m.data)) !== 0) {
    throw new Error(`message ${n - 1}: the indexed and stream readings differ`);
  }
  if (m.logTime < lastTime) throw new Error(`message ${n - 1} goes back in time`);
  lastTime = m.logTime;
  const topic = indexed.channelsById.get(m.channelId).topic;
  out.counts[topic] = (out.counts[topic] ?? 0) + 1;
  const json = JSON.parse(text.decode(m.data));
  const schemaName = indexed.schemasById.get(indexed.channelsById.get(m.channelId).schemaId)?.name;
  if (schemaName?.startsWith("foxglove.")) {
    const validate = validatorOf(schemaName);
    if (!validate) throw new Error(`@foxglove/schemas has no schema ${schemaName}`);
    if (validate(json)) {
      out.validated[schemaName] = (out.validated[schemaName] ?? 0) + 1;
    } else if (out.invalid.length < 10) {
      out.invalid.push({ topic, errors: ajv.errorsText(validate.errors) });
    }
  }
  if (topic === "/trial") out.trials.push({ id: json.id, label: json.label, outcome: json.outcome,
                                            poses: json.poses.length, time: Number(m.logTime) });
  if (topic.startsWith("/points/")) {
    out.clouds.push({ topic, stride: json.point_stride,
                      bytes: Buffer.from(json.data, "base64").length });
  }
  if (topic === "/camera/depth") {
    out.images.push({ width: json.width, height: json.height, encoding: json.encoding,
                      bytes: Buffer.from(json.data, "base64").length });
  }
  if (topic.startsWith("/scene/")) {
    out.scene_entities[topic] = (out.scene_entities[topic] ?? 0) + json.entities.length;
  }
  if (topic === "/replay/state") out.replay_times.push(Number(m.logTime));
}
if (n !== streamed.length) throw new Error(`indexed ${n} messages, streamed ${streamed.length}`);
out.messages = n;
console.log(JSON.stringify(out));
