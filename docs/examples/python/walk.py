"""A trot client in Python: create a run on the built-in robot, watch it, print its best gait.

Stubs are generated from proto/ at start-up (pip install grpcio grpcio-tools; docs/api.md):
    python docs/examples/python/walk.py --coordinator 127.0.0.1:50051 --evaluations 40
Prints the best gait as JSON (as `trot eval --gait` and `trot export --gait` read it).
"""
import argparse, json, pathlib, sys, tempfile
import grpc
from grpc_tools import protoc

PROTO = pathlib.Path(__file__).resolve().parents[3] / "proto"
STUBS = tempfile.mkdtemp(prefix="trot-stubs-")
if protoc.main(["protoc", f"-I{PROTO}", f"--python_out={STUBS}", f"--grpc_python_out={STUBS}",
                str(PROTO / "trot/v1/trot.proto")]) != 0:
    sys.exit("generating the stubs failed")
sys.path.insert(0, STUBS)
from trot.v1 import trot_pb2 as pb, trot_pb2_grpc as rpc  # noqa: E402

args = argparse.ArgumentParser()
args.add_argument("--coordinator", default="127.0.0.1:50051")
args.add_argument("--evaluations", type=int, default=40)
args.add_argument("--candidates", type=int, default=4)
args.add_argument("--seed", type=int, default=1)
args.add_argument("--duration", type=float, default=10.0, help="seconds per episode")
args = args.parse_args()

trot = rpc.TrotServiceStub(grpc.insecure_channel(args.coordinator))
spec = pb.RunSpec(evaluations=args.evaluations, candidates=args.candidates, seed=args.seed,
                  settings=pb.EpisodeSettings(duration=args.duration, settle=0.5))
run = trot.CreateRun(pb.CreateRunRequest(spec=spec, robot=pb.RobotRef(builtin="builtin:trotbot")))
print(f"run {run.id}: {run.total_rounds} rounds", file=sys.stderr)
for update in trot.WatchRun(pb.GetRunRequest(id=run.id)):
    for r in update.rounds:
        print(f"round {r.round}: best {r.best_fitness:.4f} m", file=sys.stderr)
run = trot.GetRun(pb.GetRunRequest(id=run.id))
if run.state != pb.RUN_STATE_SUCCEEDED:
    sys.exit(f"run {run.id} ended {pb.RunState.Name(run.state)}: {run.error}")
gait = run.best_gait
print(json.dumps({"omega": gait.omega, "amplitude": list(gait.amplitude),
                  "phase": list(gait.phase), "offset": list(gait.offset)}))
