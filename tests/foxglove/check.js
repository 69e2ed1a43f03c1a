// Read an MCAP as the Foxglove app does and report what it would refuse.
//
// Usage: node check.js FILE.mcap   (with @mcap/core, @foxglove/schemas and fzstd on
// NODE_PATH; tests/test_foxglove.py installs them into a cache directory).
// Prints one JSON object: {topics: {topic: {schema, messages}}, errors: [...]}.
// The MCAP is read with Foxglove's own reader (@mcap/core's indexed reader, which
// needs the summary and chunk indexes); each JSON Schema goes through the rule of
// Foxglove's parseJsonSchema (one type name per field); each message is parsed as
// strict JSON; a foxglove.* schema must match @foxglove/schemas field for field.
"use strict";
const fs = require("fs");
const { McapIndexedReader } = require("@mcap/core");
const canonical = require("@foxglove/schemas/jsonschema");
const fzstd = require("fzstd");

const SCALARS = new Set(["boolean", "number", "integer"]);

function schemaErrors(schema, path) {
  if (schema.type !== "object") {
    return [`${path || "<root>"}: expected "type": "object", got ${JSON.stringify(schema.type)}`];
  }
  const errors = [];
  for (const [name, field] of Object.entries(schema.properties || {})) {
    const p = path ? `${path}.${name}` : name;
    if (Array.isArray(field.oneOf)) {
      if (!field.oneOf.every((a) => typeof a.const === "number")) {
        errors.push(`${p}: oneOf alternatives must have number values`);
      }
      continue;
    }
    if (SCALARS.has(field.type)) continue;
    if (field.type === "string") {
      if (![undefined, "base64"].includes(field.contentEncoding)) {
        errors.push(`${p}: unsupported contentEncoding ${field.contentEncoding}`);
      }
    } else if (field.type === "object") {
      errors.push(...schemaErrors(field, p));
    } else if (field.type === "array") {
      const items = field.items || {};
      if (items.type === "object") errors.push(...schemaErrors(items, p));
      else if (!(SCALARS.has(items.type) || (items.type === "string" && !items.contentEncoding))) {
        errors.push(`${p}: unsupported array item type ${JSON.stringify(items.type)}`);
      }
    } else {
      errors.push(`${p}: unsupported type ${JSON.stringify(field.type)}`);
    }
  }
  return errors;
}

// The shape of a schema without its prose: field names, types, encodings, nesting.
function shape(schema) {
  if (schema === null || typeof schema !== "object") return schema;
  if (Array.isArray(schema)) return schema.map(shape);
  const out = {};
  for (const key of Object.keys(schema).sort()) {
    if (["description", "$comment", "$schema"].includes(key)) continue;
    out[key] = shape(schema[key]);
  }
  return out;
}

async function main() {
  const bytes = fs.readFileSync(process.argv[2]);
  const readable = {
    size: async () => BigInt(bytes.length),
    read: async (offset, size) => bytes.subarray(Number(offset), Number(offset + size)),
  };
  const reader = await McapIndexedReader.Initialize({
    readable,
    decompressHandlers: { zstd: (data, size) => fzstd.decompress(data, new Uint8Array(Number(size))) },
  });
  const report = { topics: {}, errors: [] };
  for (const channel of reader.channelsById.values()) {
    const schema = reader.schemasById.get(channel.schemaId);
    const entry = { schema: schema ? schema.name : null, messages: 0 };
    report.topics[channel.topic] = entry;
    if (!schema || schema.encoding !== "jsonschema") {
      report.errors.push(`${channel.topic}: no jsonschema schema`);
      continue;
    }
    const parsed = JSON.parse(new TextDecoder().decode(schema.data));
    for (const e of schemaErrors(parsed, "")) report.errors.push(`${channel.topic}: ${e}`);
    if (schema.name.startsWith("foxglove.")) {
      const ref = canonical[schema.name.slice("foxglove.".length)];
      if (!ref) report.errors.push(`${channel.topic}: ${schema.name} is not a Foxglove schema`);
      else if (JSON.stringify(shape(ref)) !== JSON.stringify(shape(parsed))) {
        report.errors.push(`${channel.topic}: ${schema.name} differs from @foxglove/schemas`);
      }
    }
  }
  for await (const message of reader.readMessages()) {
    const channel = reader.channelsById.get(message.channelId);
    try {
      JSON.parse(new TextDecoder().decode(message.data));
    } catch (e) {
      report.errors.push(`${channel.topic}: message at ${message.logTime} is not JSON`);
    }
    report.topics[channel.topic].messages += 1;
  }
  process.stdout.write(JSON.stringify(report));
}

main().catch((e) => {
  process.stderr.write(String(e && e.stack ? e.stack : e));
  process.exit(1);
});
