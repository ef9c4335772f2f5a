#!/usr/bin/python3
"""Writes the small ONNX models the 2D segmentation tests load, with weights chosen so that the
instances they must yield are known exactly (tests/unit/segmentation/image_segmenter_test.cpp
states them). Uses only ops that OpenCV 4.6's ONNX importer takes: GlobalAveragePool, Conv,
Reshape, Add.

usage: make_test_models.py OUT_DIR
"""
import os
import sys

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

OPSET = 11


def save(graph, path):
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)])
    model.ir_version = 6
    onnx.checker.check_model(model)
    onnx.save(model, path)


def init(name, array):
    return numpy_helper.from_array(np.asarray(array, dtype=np.float32), name)


def constant_rows(prefix, rows, size):
    """Nodes computing a 1 x R x N tensor equal to `rows` (R x N) from the image: the image's
    mean per channel times zero weights plus the values as the bias, reshaped."""
    r, n = rows.shape
    nodes = [
        helper.make_node("GlobalAveragePool", ["images"], [prefix + "_gap"]),
        helper.make_node("Conv", [prefix + "_gap", prefix + "_w", prefix + "_b"],
                         [prefix + "_flat"], kernel_shape=[1, 1]),
        helper.make_node("Reshape", [prefix + "_flat", prefix + "_shape"], [prefix]),
    ]
    inits = [
        init(prefix + "_w", np.zeros((r * n, 3, 1, 1))),
        init(prefix + "_b", rows.reshape(-1)),
        numpy_helper.from_array(np.array([1, r, n], dtype=np.int64), prefix + "_shape"),
    ]
    return nodes, inits


def yolo_model(path, rows, protos, size=64):
    """YOLOv8-seg layout: output0 1 x (4+nc+nm) x N (given `rows`), output1 1 x nm x mh x mw
    (given `protos`, added to a zero convolution of the image at stride 4). protos None gives
    the detection-only layout (output0 only)."""
    nodes, inits = constant_rows("output0", rows, size)
    outputs = [helper.make_tensor_value_info("output0", TensorProto.FLOAT, [1, *rows.shape])]
    if protos is not None:
        nm, mh, mw = protos.shape
        stride = size // mh
        nodes += [
            helper.make_node("Conv", ["images", "p_w", "p_b"], ["p_zero"],
                             kernel_shape=[stride, stride], strides=[stride, stride]),
            helper.make_node("Add", ["p_zero", "p_values"], ["output1"]),
        ]
        inits += [
            init("p_w", np.zeros((nm, 3, stride, stride))),
            init("p_b", np.zeros(nm)),
            init("p_values", protos.reshape(1, nm, mh, mw)),
        ]
        outputs.append(helper.make_tensor_value_info("output1", TensorProto.FLOAT,
                                                     [1, nm, mh, mw]))
    graph = helper.make_graph(
        nodes, "yolo_test",
        [helper.make_tensor_value_info("images", TensorProto.FLOAT, [1, 3, size, size])],
        outputs, inits)
    save(graph, path)


# Anchors of the YOLO test model, in the 64 x 64 input: cx, cy, w, h, score per class
# (cup, bottle, chair), mask coefficients (2). The test image is 128 x 64: scale 0.5, 16 rows
# of padding above and below.
ANCHORS = [
    # cx  cy  w   h    cup  bottle chair   c0   c1
    (16, 24, 16, 8, 0.90, 0.00, 0.00, 10.0, 0.0),  # cup, full box
    (17, 24, 16, 8, 0.80, 0.00, 0.00, 10.0, 0.0),  # cup overlapping the first: suppressed
    (17, 24, 16, 8, 0.00, 0.70, 0.00, 0.0, 10.0),  # bottle on that box: kept, upper half
    (48, 40, 8, 8, 0.00, 0.00, 0.20, 10.0, 0.0),   # chair below the score threshold
    (48, 40, 8, 8, 0.00, 0.00, 0.60, 10.0, 0.0),   # chair, full box
    (40, 24, 8, 8, 0.85, 0.00, 0.00, 10.0, 0.0),   # cup apart from the first: kept
]


def yolo_rows(with_coeffs):
    a = np.array(ANCHORS, dtype=np.float32).T  # 9 x 6
    return a if with_coeffs else a[:7]


def yolo_protos():
    p = np.zeros((2, 16, 16), dtype=np.float32)
    p[0] = 1.0  # everywhere inside
    p[1, :6, :] = 1.0  # rows 0..5 of the 16 x 16 grid (input y < 24) inside
    p[1, 6:, :] = -1.0
    return p


def semantic_model(path, h=8, w=12):
    """Semantic layout, 1 x 3 x h x w logits from a 1x1 convolution of the RGB input in [0, 1]:
    background 0.5, cup 3R - 3G - 3B, bottle 2G - 3R - 3B: black and white pixels are
    background, red ones cup, green ones bottle (with a lower probability than cup's)."""
    weights = np.array([[0, 0, 0], [3, -3, -3], [-3, 2, -3]], dtype=np.float32).reshape(3, 3, 1, 1)
    bias = np.array([0.5, 0.0, 0.0], dtype=np.float32)
    graph = helper.make_graph(
        [helper.make_node("Conv", ["input", "w", "b"], ["out"], kernel_shape=[1, 1])],
        "semantic_test",
        [helper.make_tensor_value_info("input", TensorProto.FLOAT, [1, 3, h, w])],
        [helper.make_tensor_value_info("out", TensorProto.FLOAT, [1, 3, h, w])],
        [init("w", weights), init("b", bias)])
    save(graph, path)


def main():
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    yolo_model(os.path.join(out, "yolo_seg.onnx"), yolo_rows(True), yolo_protos())
    yolo_model(os.path.join(out, "yolo_det.onnx"), yolo_rows(False), None)
    semantic_model(os.path.join(out, "semantic.onnx"))
    # The same logits at the size of the server tests' synthetic frames.
    semantic_model(os.path.join(out, "semantic_320x240.onnx"), h=240, w=320)
    # Misfits: a semantic model where YOLO is expected, and a file that is no model at all.
    with open(os.path.join(out, "garbage.onnx"), "wb") as f:
        f.write(b"this is not an ONNX model\n" * 8)


if __name__ == "__main__":
    main()
