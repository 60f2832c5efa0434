// Reads a fly_g1 MCAP bag with Foxglove's own libraries and prints a JSON summary on stdout.
//
// Usage: node decode.mjs BAG.mcap
//
// The file is opened with @mcap/core's indexed reader (summary, chunk indexes, CRCs checked); each
// channel's ros2msg schema is parsed with @foxglove/rosmsg and its CDR messages are decoded with
// @foxglove/rosmsg2-serialization, as Foxglove does. The decode must consume the whole payload but for
// the zero padding to the next 4-byte boundary that Fast DDS appends (a MarkerArray ends in a bool);
// anything else left over counts as a mismatch (`trailing`). Exit status 0 on success, 1 on any error (message on stderr).
import { open } from "node:fs/promises";

import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import { McapIndexedReader } from "@mcap/core";

const TOPICS = ["/tf", "/tf_static", "/robot_description", "/fly_g1/terrain"];

async function main(path) {
  const handle = await open(path, "r");
  try {
    const readable = {
      size: async () => BigInt((await handle.stat()).size),
      read: async (offset, size) => {
        const buf = new Uint8Array(Number(size));
        const { bytesRead } = await handle.read(buf, 0, buf.length, Number(offset));
        if (bytesRead !== buf.length) throw new Error(`short read at ${offset}`);
        return buf;
      },
    };
    const reader = await McapIndexedReader.Initialize({ readable });
    const readers = new Map();
    const byTopic = {};
    for (const channel of reader.channelsById.values()) {
      if (!TOPICS.includes(channel.topic)) continue;
      const schema = reader.schemasById.get(channel.schemaId);
      if (channel.messageEncoding !== "cdr" || schema?.encoding !== "ros2msg") {
        throw new Error(`${channel.topic}: encoding ${channel.messageEncoding} / ${schema?.encoding}`);
      }
      const text = new TextDecoder().decode(schema.data);
      readers.set(channel.id, new MessageReader(parse(text, { ros2: true })));
      byTopic[channel.topic] = { schema: schema.name, messages: 0, trailing: 0 };
    }
    const summary = { topics: byTopic, tf_frames: [], tf_parents: [], tf_static_frames: [] };
    const frames = new Set();
    const parents = new Set();
    for await (const record of reader.readMessages({ topics: TOPICS, validateCrcs: true })) {
      const channel = reader.channelsById.get(record.channelId);
      const decoder = readers.get(record.channelId);
      const msg = decoder.readMessage(record.data);
      const entry = byTopic[channel.topic];
      entry.messages += 1;
      const rest = record.data.subarray(decoder.lastReadByteLength());
      if (rest.length >= 4 || rest.some((b) => b !== 0)) entry.trailing += 1;
      if (channel.topic === "/tf") {
        for (const t of msg.transforms) {
          frames.add(t.child_frame_id);
          parents.add(t.header.frame_id);
        }
        summary.tf_transforms = msg.transforms.length;
        summary.pelvis = msg.transforms.find((t) => t.child_frame_id === "pelvis")?.transform ?? null;
      } else if (channel.topic === "/tf_static") {
        summary.tf_static_frames = msg.transforms.map((t) => t.child_frame_id);
      } else if (channel.topic === "/robot_description") {
        summary.urdf_length = msg.data.length;
        summary.urdf_links = [...msg.data.matchAll(/<link\s+name="([^"]+)"/g)].map((m) => m[1]);
      } else if (channel.topic === "/fly_g1/terrain") {
        summary.marker_count = msg.markers.length;
        summary.marker_actions = msg.markers.map((m) => m.action);
        summary.marker_frames = [...new Set(msg.markers.map((m) => m.header.frame_id))];
      }
    }
    summary.tf_frames = [...frames].sort();
    summary.tf_parents = [...parents].sort();
    process.stdout.write(JSON.stringify(summary) + "\n");
  } finally {
    await handle.close();
  }
}

if (process.argv.length !== 3) {
  process.stderr.write("usage: node decode.mjs BAG.mcap\n");
  process.exit(2);
}
main(process.argv[2]).catch((err) => {
  process.stderr.write(`${err.stack ?? err}\n`);
  process.exit(1);
});
