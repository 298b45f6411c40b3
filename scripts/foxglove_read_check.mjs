// Reads an MCAP file the way Foxglove Studio does: @mcap/core's indexed reader with zstd,
// Protobuf schemas decoded from their FileDescriptorSet with protobufjs.
import { McapIndexedReader } from "@mcap/core";
import zstd from "@foxglove/wasm-zstd";
import protobuf from "protobufjs";
import descriptor from "protobufjs/ext/descriptor/index.js";
import { open } from "node:fs/promises";

const path = process.argv[2];
await zstd.isLoaded;
const handle = await open(path, "r");
const size = (await handle.stat()).size;
const readable = {
  size: async () => BigInt(size),
  read: async (offset, length) => {
    const buffer = new Uint8Array(Number(length));
    await handle.read(buffer, 0, Number(length), Number(offset));
    return buffer;
  },
};
const reader = await McapIndexedReader.Initialize({
  readable,
  decompressHandlers: { zstd: (data, size) => zstd.decompress(data, Number(size)) },
});
const decoders = new Map();
for (const [id, channel] of reader.channelsById) {
  const schema = reader.schemasById.get(channel.schemaId);
  if (channel.messageEncoding === "protobuf") {
    const set = descriptor.FileDescriptorSet.decode(schema.data);
    const root = protobuf.Root.fromDescriptor(set);
    decoders.set(id, (bytes) => root.lookupType(schema.name).decode(bytes));
  } else {
    decoders.set(id, (bytes) => JSON.parse(new TextDecoder().decode(bytes)));
  }
}
const counts = {};
const first = {};
for await (const message of reader.readMessages()) {
  const channel = reader.channelsById.get(message.channelId);
  const decoded = decoders.get(message.channelId)(message.data);
  counts[channel.topic] = (counts[channel.topic] ?? 0) + 1;
  if (!(channel.topic in first)) {
    const s = reader.schemasById.get(channel.schemaId).name;
    let summary = "";
    if (s === "foxglove.RawImage") summary = `${decoded.width}x${decoded.height} ${decoded.encoding} ${decoded.data.length} bytes`;
    else if (s === "foxglove.PointCloud") summary = `${decoded.data.length / (decoded.pointStride ?? decoded.point_stride)} points, fields ${decoded.fields.map((f) => f.name).join(",")}`;
    else if (s === "foxglove.FrameTransforms") summary = `${decoded.transforms.length} transforms, e.g. ${decoded.transforms[5].childFrameId ?? decoded.transforms[5].child_frame_id}`;
    else if (s === "foxglove.CameraCalibration") summary = `K=${decoded.K.slice(0, 3).join(",")}`;
    else summary = JSON.stringify(decoded).slice(0, 80);
    first[channel.topic] = `${s}: ${summary}`;
  }
}
for (const topic of Object.keys(counts)) console.log(`${topic}  ${counts[topic]} msgs  ${first[topic]}`);
const names = [];
for await (const m of reader.readMetadata()) names.push(m.name);
console.log("metadata:", names.join(", "));
