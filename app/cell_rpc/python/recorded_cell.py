#!/usr/bin/env python3
"""A binpick cell server in Python: the starting point of a real cell's driver.

It serves a recorded session (a folder that `binpick collect --record DIR` writes, or one a
lab writes from its own camera and arm) over the binpick cell protocol
(app/cell_rpc/binpick_cell.proto, docs/robot-cell.md). Nothing moves: each NewPile takes the
next recorded pile, each Capture the pile's next depth frame (a 16-bit PNG, sent as it is),
each Execute the pile's next recorded outcome.

To drive a real cell, replace the three methods marked LAB below with calls to your camera and
your arm controller; everything else (the protocol version, the token, the message checks,
the streaming of phases) stays.

Run:  PYTHONPATH=build/gen/python python3 app/cell_rpc/python/recorded_cell.py FOLDER \
          [--listen 127.0.0.1:50051] [--token-file FILE]
Then: binpick collect STORE --cell grpc://127.0.0.1:50051

Debian 12 packages: python3-grpcio, python3-protobuf. Exit codes: 0 stopped by Ctrl-C or
SIGTERM, 1 a folder it cannot serve, 2 bad arguments.
"""

import argparse
import concurrent.futures
import hmac
import json
import os
import signal
import sys
import threading

try:
    import grpc
    import binpick_cell_pb2 as pb
    import binpick_cell_pb2_grpc as pb_grpc
except ImportError as e:  # pragma: no cover - a setup error, said in one line
    sys.exit(f"recorded_cell: {e}: install python3-grpcio and python3-protobuf, and put the "
             "generated stubs on the path (PYTHONPATH=build/gen/python)")

PROTOCOL = pb.PROTOCOL_VERSION_CURRENT
MAX_MESSAGE = 64 << 20
PHASES = {"approach": pb.PHASE_APPROACH, "closing": pb.PHASE_CLOSING,
          "lift": pb.PHASE_LIFT, "transfer": pb.PHASE_TRANSFER}
RESULTS = {"success": pb.RESULT_SUCCESS, "missed": pb.RESULT_MISSED,
           "dropped": pb.RESULT_DROPPED, "still-in-box": pb.RESULT_STILL_IN_BOX,
           "wrong-part": pb.RESULT_WRONG_PART, "blocked": pb.RESULT_BLOCKED}


class RecordingError(Exception):
    """A folder that is not a recording binpick can serve."""


def pose(j):
    """A protocol Pose from {"translation": [x, y, z], "rotation": [9 values, row-major]}."""
    t, r = j["translation"], j["rotation"]
    if len(t) != 3 or len(r) != 9:
        raise RecordingError(f"a pose needs 3 translation and 9 rotation values: {j}")
    return pb.Pose(x=t[0], y=t[1], z=t[2], rotation=r, qw=1)


def read_json(path):
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except (OSError, ValueError) as e:
        raise RecordingError(f"{path}: {e}") from e


class Recording:
    """The folder: cell.json and piles/NNNN/{capture-K.png, capture-K.json, execute-K.json}."""

    def __init__(self, folder):
        self.folder = folder
        self.cell = read_json(os.path.join(folder, "cell.json"))
        if self.cell.get("format") != "binpick-cell-recording" or self.cell.get("version") != 1:
            raise RecordingError(f"{folder}/cell.json: not a binpick cell recording of version 1")
        piles = os.path.join(folder, "piles")
        self.piles = sorted(os.listdir(piles)) if os.path.isdir(piles) else []
        if not self.piles:
            raise RecordingError(f"{folder}: no piles/ to serve")

    def pile_file(self, pile, name):
        return os.path.join(self.folder, "piles", self.piles[pile], name)


class RecordedCell(pb_grpc.CellServicer):
    """The protocol's six calls over a Recording. One call at a time reaches the cell."""

    def __init__(self, recording, token):
        self.rec = recording
        self.token = token
        self.lock = threading.Lock()
        self.pile = -1
        self.captures = 0
        self.executes = 0
        self.in_bin = None

    # ------------------------------------------------------------------ checks of every call
    def admit(self, context, protocol):
        if self.token:
            sent = dict(context.invocation_metadata()).get("authorization", "")
            if not hmac.compare_digest(sent.encode(), f"Bearer {self.token}".encode()):
                context.abort(grpc.StatusCode.UNAUTHENTICATED, "missing or wrong token")
        if protocol != PROTOCOL:
            context.abort(grpc.StatusCode.FAILED_PRECONDITION,
                          f"the client speaks protocol version {protocol}, "
                          f"this cell version {PROTOCOL}")

    def pile_state(self):
        if self.in_bin is None:
            return pb.PileState(known=False)
        return pb.PileState(known=True, in_bin=self.in_bin)

    # ------------------------------------------------------------------ the calls
    def Describe(self, request, context):
        self.admit(context, request.protocol)
        c = self.rec.cell
        cam = c["camera"]
        return pb.DescribeReply(
            protocol=PROTOCOL, name=c["name"], simulated=c["simulated"], part=c["part"],
            part_mesh_sha256=c.get("part_mesh_sha256", ""), num_parts=c["num_parts"],
            bin=pb.Bin(**c["bin"]), gripper_json=json.dumps(c["gripper"]),
            intrinsics=pb.Intrinsics(**cam), camera_pose=pose(c["X_WC"]),
            digest=c.get("digest", ""),
            settings_json=json.dumps(c["settings"]) if "settings" in c else "")

    def NewPile(self, request, context):
        self.admit(context, request.protocol)
        with self.lock:
            if self.pile + 1 >= len(self.rec.piles):
                context.abort(grpc.StatusCode.OUT_OF_RANGE,
                              f"the recording holds {len(self.rec.piles)} piles, all served")
            self.pile += 1
            self.captures = self.executes = 0
            self.in_bin = self.new_pile(request.seed)
            return pb.PileReply(pile=self.pile_state())

    def Reset(self, request, context):
        self.admit(context, request.protocol)
        with self.lock:
            return pb.PileReply(pile=self.pile_state())

    def Capture(self, request, context):
        self.admit(context, request.protocol)
        with self.lock:
            if self.pile < 0:
                context.abort(grpc.StatusCode.FAILED_PRECONDITION, "Capture before NewPile")
            return self.capture(context)

    def Execute(self, request, context):
        self.admit(context, request.protocol)
        if not 0 <= request.grasp_opening <= request.preshape_opening:
            context.abort(grpc.StatusCode.INVALID_ARGUMENT,
                          f"openings {request.preshape_opening} m (preshape), "
                          f"{request.grasp_opening} m (grasp): must be 0 <= grasp <= preshape")
        with self.lock:
            if self.pile < 0:
                context.abort(grpc.StatusCode.FAILED_PRECONDITION, "Execute before NewPile")
            yield from self.execute(request, context)

    def Health(self, request, context):
        self.admit(context, PROTOCOL)
        return pb.HealthReply(protocol=PROTOCOL, ready=True,
                              status=f"recording {self.rec.folder}, {len(self.rec.piles)} piles")

    # ------------------------------------------------------------------ LAB: replace these
    def new_pile(self, seed):
        """LAB: have the bin refilled (or ask the operator); return the in-bin flags or None."""
        state = read_json(self.rec.pile_file(self.pile, "pile.json"))
        return state.get("in_bin")

    def capture(self, context):
        """LAB: grab a frame from the camera (depth in millimetres) and the camera pose."""
        k = self.captures
        png_path = self.rec.pile_file(self.pile, f"capture-{k}.png")
        if not os.path.exists(png_path):
            context.abort(grpc.StatusCode.OUT_OF_RANGE,
                          f"pile {self.rec.piles[self.pile]} holds {k} captures, all served")
        self.captures += 1
        meta = read_json(self.rec.pile_file(self.pile, f"capture-{k}.json"))
        with open(png_path, "rb") as f:
            png = f.read()
        return pb.CaptureReply(intrinsics=pb.Intrinsics(**self.rec.cell["camera"]),
                               camera_pose=pose(meta["X_WC"]), depth_unit=meta["depth_unit"],
                               depth_png=png)

    def execute(self, request, context):
        """LAB: move the arm (request.grasp_pose, request.joints), yield each phase as it
        begins, then the outcome the cell observed."""
        k = self.executes
        path = self.rec.pile_file(self.pile, f"execute-{k}.json")
        if not os.path.exists(path):
            context.abort(grpc.StatusCode.OUT_OF_RANGE,
                          f"pile {self.rec.piles[self.pile]} holds {k} picks, all served")
        self.executes += 1
        rec = read_json(path)
        o = rec["outcome"]
        # a recording keeps no phase times: say the approach began, as a driver would when it
        # sends the arm off (a real driver yields each phase as its controller reports it)
        yield pb.ExecuteEvent(phase=pb.PhaseEvent(phase=pb.PHASE_APPROACH, time=0.0))
        out = pb.Outcome(success=o["success"], result=RESULTS[o["result"]],
                         final_opening=o["final_opening"], duration=o["duration"],
                         held_part=o["held_part"])
        for c in o["contacts"]:
            contact = out.contacts.add(finger=c["finger"], part=c["part"],
                                       phase=PHASES[c["phase"]], time=c["time"])
            for key in ("peak_force", "part_moved"):
                if c.get(key) is not None:
                    setattr(contact, key, c[key])
        for key in ("slip", "slip_angle", "target_push", "lost_slip", "peak_hand_force",
                    "approach_shortfall", "opening_after_lift", "held_mass"):
            if o.get(key) is not None:
                setattr(out, key, o[key])
        for key in ("lost_phase", "stop_phase"):
            if o.get(key) is not None:
                setattr(out, key, PHASES[o[key]])
        self.in_bin = rec.get("in_bin")
        out.pile.CopyFrom(self.pile_state())
        yield pb.ExecuteEvent(outcome=out)


def is_loopback(listen):
    host = listen.rsplit(":", 1)[0].strip("[]")
    return host in ("localhost", "::1") or host.startswith("127.")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folder", help="a recording (binpick collect --record DIR)")
    parser.add_argument("--listen", default="127.0.0.1:50051",
                        help="HOST:PORT (port 0: a free one, printed); off the loopback a token "
                             "is required")
    parser.add_argument("--token-file", help="first line: the token every call must carry")
    args = parser.parse_args()
    token = os.environ.get("BINPICK_CELL_TOKEN", "")
    if args.token_file:
        with open(args.token_file, encoding="utf-8") as f:
            token = f.readline().strip()
    if not is_loopback(args.listen) and not token:
        parser.exit(2, f"recorded_cell: --listen {args.listen}: an address other than the "
                       "loopback needs a token (--token-file or BINPICK_CELL_TOKEN)\n")
    try:
        recording = Recording(args.folder)
    except RecordingError as e:
        sys.exit(f"recorded_cell: error: {e}")
    server = grpc.server(concurrent.futures.ThreadPoolExecutor(max_workers=4),
                         options=[("grpc.max_receive_message_length", MAX_MESSAGE),
                                  ("grpc.max_send_message_length", MAX_MESSAGE)])
    pb_grpc.add_CellServicer_to_server(RecordedCell(recording, token), server)
    port = server.add_insecure_port(args.listen)
    if port == 0:
        sys.exit(f"recorded_cell: error: --listen {args.listen}: cannot listen there")
    server.start()
    host = args.listen.rsplit(":", 1)[0]
    print(f"recorded cell: serving {args.folder} ({len(recording.piles)} piles, "
          f"{recording.cell['part']}) on {host}:{port}; Ctrl-C stops", flush=True)
    stop = threading.Event()
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, lambda *_: stop.set())
    stop.wait()
    server.stop(grace=2).wait()
    print("recorded cell: stopped", flush=True)


if __name__ == "__main__":
    main()
