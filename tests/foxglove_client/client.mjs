// Foxglove's own protocol client (@foxglove/ws-protocol's FoxgloveClient,
// on the `ws` package) against multirotor_foxglove, for
// tests/test_foxglove_client.py:
//
//   node client.mjs URL OFFER SECONDS [GOAL_X,GOAL_Y,GOAL_Z]
//
// OFFER: `websocket` (foxglove.websocket.v1 only, as FoxgloveClient and
// Lichtblick before December 2025 offer) or `sdk` (foxglove.sdk.v1 first).
// Subscribes to /state and /stabilizer/status, decodes every message with
// @foxglove/rosmsg2-serialization from the advertised ros2msg schema, and
// prints one JSON line a message: topic, header stamp, the CDR payload (hex)
// and a few decoded fields. With GOAL, once a state of t >= 1 s has come, sends a
// geometry_msgs/PoseStamped goal_pose in cdr, written with the library's
// MessageWriter from the schema the bridge advertises for /pose.
import wsProtocol from "@foxglove/ws-protocol";
import rosmsg from "@foxglove/rosmsg";
import serialization from "@foxglove/rosmsg2-serialization";
import WebSocket from "ws";

// CommonJS packages: their named exports through the default one
const { FoxgloveClient } = wsProtocol;
const { parse } = rosmsg;
const { MessageReader, MessageWriter } = serialization;

const [url, offer, seconds, goal] = process.argv.slice(2);
const protocols =
  offer === "sdk" ? ["foxglove.sdk.v1", FoxgloveClient.SUPPORTED_SUBPROTOCOL] : [FoxgloveClient.SUPPORTED_SUBPROTOCOL];
const ws = new WebSocket(url, protocols);
const client = new FoxgloveClient({ ws });
const wanted = ["/state", "/stabilizer/status"];
const subs = new Map(); // subscription id -> { topic, reader }
let goalSent = false;
let poseSchema = null;
const out = (o) => process.stdout.write(JSON.stringify(o) + "\n");

client.on("open", () => out({ event: "open", protocol: ws.protocol }));
client.on("error", (e) => out({ event: "error", error: String(e) }));
client.on("serverInfo", (i) => out({ event: "serverInfo", name: i.name, capabilities: i.capabilities }));
client.on("advertise", (channels) => {
  for (const c of channels) {
    if (c.topic === "/pose") poseSchema = c.schema;
    if (!wanted.includes(c.topic) || [...subs.values()].some((s) => s.topic === c.topic)) continue;
    const reader = new MessageReader(parse(c.schema, { ros2: true }));
    subs.set(client.subscribe(c.id), { topic: c.topic, reader });
    out({ event: "subscribed", topic: c.topic, schemaName: c.schemaName, encoding: c.encoding });
  }
});
client.on("message", ({ subscriptionId, data }) => {
  const s = subs.get(subscriptionId);
  if (!s) return;
  const bytes = new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
  const m = s.reader.readMessage(bytes);
  const line = {
    topic: s.topic,
    stamp: [m.header.stamp.sec, m.header.stamp.nanosec],
    cdr: Buffer.from(bytes).toString("hex"),
  };
  if (s.topic === "/state") line.position = [m.position.x, m.position.y, m.position.z];
  else line.mode = m.mode ?? null;
  out(line);
  // the goal once the flight is under way (simulated t >= 1 s, after the
  // fault at 0.5 s): a goal before the stabilizer has its first state is
  // refused ("no state yet"), and the first states reach this client first
  const t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9;
  if (goal && s.topic === "/state" && !goalSent && poseSchema && t >= 1.0) {
    goalSent = true;
    const [x, y, z] = goal.split(",").map(Number);
    const writer = new MessageWriter(parse(poseSchema, { ros2: true }));
    const cid = client.advertise({ topic: "goal_pose", encoding: "cdr", schemaName: "geometry_msgs/msg/PoseStamped" });
    const msg = {
      header: { stamp: { sec: 0, nanosec: 0 }, frame_id: "world" },
      pose: { position: { x, y, z }, orientation: { x: 0, y: 0, z: 0, w: 1 } },
    };
    // the bridge learns the channel from the advertise; give it a moment
    setTimeout(() => {
      client.sendMessage(cid, writer.writeMessage(msg));
      out({ event: "goal", goal: [x, y, z] });
    }, 300);
  }
});
setTimeout(() => {
  client.close();
  process.exit(0);
}, Number(seconds) * 1000);
