#!/usr/bin/python3
"""Checks a `ddq export` model with the ONNX reference checker (Debian's python3-onnx).

usage: /usr/bin/python3 check_model.py MODEL.onnx

Runs onnx.checker.check_model(full_check=True) (which includes strict shape inference), then
checks what a robot-side runtime relies on: IR version 8, default-domain opset 13, Gemm and Relu
nodes only, input "obs" float [N, 30] and output "q" float [N, |A|], and the ddq.* metadata keys
with well-formed values. Prints "ok: ..." and exits 0, or prints the problems and exits 1.
"""
import json
import sys

try:
    import onnx
    from onnx import checker, helper, shape_inference
except ImportError as e:
    print("check_model.py: python3-onnx is missing (run scripts/setup): %s" % e, file=sys.stderr)
    sys.exit(2)

REQUIRED_KEYS = [
    "ddq.actions", "ddq.action_set", "ddq.observation", "ddq.dynamics", "ddq.layers",
    "ddq.policy_version", "ddq.episodes", "ddq.algorithm", "ddq.snapshot_sha256",
]


def dims(value_info):
    shape = value_info.type.tensor_type.shape
    return [d.dim_param if d.HasField("dim_param") else d.dim_value for d in shape.dim]


def main(path):
    problems = []
    model = onnx.load(path)
    checker.check_model(model, full_check=True)
    inferred = shape_inference.infer_shapes(model, check_type=True, strict_mode=True)

    if model.ir_version != 8:
        problems.append("ir_version %d, want 8" % model.ir_version)
    opsets = {o.domain: o.version for o in model.opset_import}
    if opsets != {"": 13}:
        problems.append("opset_import %s, want {'': 13}" % opsets)
    if model.producer_name != "ddq":
        problems.append("producer_name %r" % model.producer_name)
    ops = sorted({n.op_type for n in model.graph.node})
    if not set(ops) <= {"Gemm", "Relu"}:
        problems.append("op types %s, want Gemm and Relu only" % ops)
    for n in model.graph.node:
        if n.op_type == "Gemm":
            attrs = {a.name: helper.get_attribute_value(a) for a in n.attribute}
            if attrs.get("transB") != 1:
                problems.append("%s: transB %s, want 1" % (n.name, attrs.get("transB")))

    meta = {p.key: p.value for p in model.metadata_props}
    for key in REQUIRED_KEYS:
        if key not in meta:
            problems.append("metadata key %s missing" % key)
    num_actions = None
    if "ddq.actions" in meta:
        actions = json.loads(meta["ddq.actions"])
        num_actions = len(actions)
        if not all(isinstance(a, list) and len(a) == 2 for a in actions):
            problems.append("ddq.actions is not a list of [ax, ay]")
    if "ddq.observation" in meta:
        o = json.loads(meta["ddq.observation"])
        end = 0
        for block in o.get("layout", []):
            if block["offset"] != end:
                problems.append("ddq.observation block %s at %d, want %d"
                                % (block["name"], block["offset"], end))
            end = block["offset"] + block["size"]
        if o.get("dim") != 30 or end != 30:
            problems.append("ddq.observation covers %d of dim %s, want 30" % (end, o.get("dim")))
        for key in ["position_scale", "velocity_scale", "lidar_range", "field_width",
                    "field_height", "field_centre"]:
            if key not in o:
                problems.append("ddq.observation has no %s" % key)
    if len(meta.get("ddq.snapshot_sha256", "")) != 64:
        problems.append("ddq.snapshot_sha256 is not 64 hex digits")

    graph = model.graph
    inputs = [(i.name, i.type.tensor_type.elem_type, dims(i)) for i in graph.input]
    outputs = [(o.name, o.type.tensor_type.elem_type, dims(o)) for o in graph.output]
    if inputs != [("obs", onnx.TensorProto.FLOAT, ["N", 30])]:
        problems.append("inputs %s, want obs float [N, 30]" % inputs)
    if outputs != [("q", onnx.TensorProto.FLOAT, ["N", num_actions])]:
        problems.append("outputs %s, want q float [N, %s]" % (outputs, num_actions))
    inferred_q = [dims(v) for v in inferred.graph.output if v.name == "q"]
    if inferred_q != [["N", num_actions]]:
        problems.append("inferred q shape %s" % inferred_q)

    if problems:
        for p in problems:
            print("FAIL: %s" % p)
        return 1
    print("ok: %s: onnx %s, %d nodes, obs [N, 30] -> q [N, %d], %d metadata keys"
          % (path, onnx.__version__, len(graph.node), num_actions, len(meta)))
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    sys.exit(main(sys.argv[1]))
