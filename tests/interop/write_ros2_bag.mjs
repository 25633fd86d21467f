// A ROS 2 bag in MCAP storage as rosbag2 writes one, made with Foxglove's own libraries
// (@mcap/core's writer, @foxglove/rosmsg's parser of .msg text, @foxglove/rosmsg2-serialization's
// CDR writer), for binpick's import to read: one depth frame on /camera/depth/image_raw
// (sensor_msgs/msg/Image, 16UC1), its sensor_msgs/msg/CameraInfo, and the camera's pose on
// /tf_static (tf2_msgs/msg/TFMessage, world → camera_optical).
// Usage: node write_ros2_bag.mjs OUT.mcap DEPTH.u16 WIDTH HEIGHT FX FY CX CY X Y Z QW QX QY QZ
//   DEPTH.u16: WIDTH × HEIGHT little-endian uint16 counts of millimetres, row by row
import { open, readFile } from "node:fs/promises";
import { McapWriter } from "@mcap/core";
import { parse } from "@foxglove/rosmsg";
import { MessageWriter } from "@foxglove/rosmsg2-serialization";

const [out, depthFile, ...nums] = process.argv.slice(2);
const [width, height, fx, fy, cx, cy, x, y, z, qw, qx, qy, qz] = nums.map(Number);
const SEP = "\n================================================================================\n";
const header = "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id";
const time = "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec";
const definitions = {
  "sensor_msgs/msg/Image": ["std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\n" +
                            "uint8 is_bigendian\nuint32 step\nuint8[] data", header, time].join(SEP),
  "sensor_msgs/msg/CameraInfo": ["std_msgs/Header header\nuint32 height\nuint32 width\n" +
                                 "string distortion_model\nfloat64[] d\nfloat64[9] k\nfloat64[9] r\n" +
                                 "float64[12] p\nuint32 binning_x\nuint32 binning_y\n" +
                                 "sensor_msgs/RegionOfInterest roi", header, time,
                                 "MSG: sensor_msgs/RegionOfInterest\nuint32 x_offset\nuint32 y_offset\n" +
                                 "uint32 height\nuint32 width\nbool do_rectify"].join(SEP),
  "tf2_msgs/msg/TFMessage": ["geometry_msgs/TransformStamped[] transforms",
                             "MSG: geometry_msgs/TransformStamped\nstd_msgs/Header header\n" +
                             "string child_frame_id\ngeometry_msgs/Transform transform", header, time,
                             "MSG: geometry_msgs/Transform\ngeometry_msgs/Vector3 translation\n" +
                             "geometry_msgs/Quaternion rotation",
                             "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z",
                             "MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1"].join(SEP),
};
const file = await open(out, "w");
let position = 0n;
const writer = new McapWriter({
  writable: {
    position: () => position,
    write: async (buffer) => {
      await file.write(buffer);
      position += BigInt(buffer.byteLength);
    },
  },
});
await writer.start({ profile: "ros2", library: "@mcap/core" });
const enc = new TextEncoder();
const channels = {};
const writers = {};
for (const [topic, type] of [["/camera/depth/image_raw", "sensor_msgs/msg/Image"],
                             ["/camera/depth/camera_info", "sensor_msgs/msg/CameraInfo"],
                             ["/tf_static", "tf2_msgs/msg/TFMessage"]]) {
  const schemaId = await writer.registerSchema({ name: type, encoding: "ros2msg",
                                                 data: enc.encode(definitions[type]) });
  channels[topic] = await writer.registerChannel({ topic, schemaId, messageEncoding: "cdr",
                                                   metadata: new Map() });
  writers[topic] = new MessageWriter(parse(definitions[type], { ros2: true }));
}
const stamp = { sec: 1766650000, nanosec: 5 };
const frame = "camera_optical";
const messages = [
  ["/tf_static", { transforms: [{ header: { stamp, frame_id: "world" }, child_frame_id: frame,
                                  transform: { translation: { x, y, z },
                                               rotation: { x: qx, y: qy, z: qz, w: qw } } }] }],
  ["/camera/depth/camera_info", { header: { stamp, frame_id: frame }, height, width,
                                  distortion_model: "plumb_bob", d: [0, 0, 0, 0, 0],
                                  k: [fx, 0, cx, 0, fy, cy, 0, 0, 1], r: [1, 0, 0, 0, 1, 0, 0, 0, 1],
                                  p: [fx, 0, cx, 0, 0, fy, cy, 0, 0, 0, 1, 0], binning_x: 0,
                                  binning_y: 0, roi: { x_offset: 0, y_offset: 0, height: 0, width: 0,
                                                       do_rectify: false } }],
  ["/camera/depth/image_raw", { header: { stamp, frame_id: frame }, height, width, encoding: "16UC1",
                                is_bigendian: 0, step: width * 2,
                                data: new Uint8Array(await readFile(depthFile)) }],
];
let t = 1766650000000000005n;
for (const [topic, message] of messages) {
  await writer.addMessage({ channelId: channels[topic], sequence: 0, logTime: t, publishTime: t,
                            data: writers[topic].writeMessage(message) });
  t += 1000n;
}
await writer.end();
await file.close();
