#!/usr/bin/env python3
"""Trains the `synthetic` grounding backend and writes models/synthetic/.

Input: a dataset folder written by perception_proc's `make_dataset` example (objects found by
the perception pipeline itself on seeded, noisy renders of the catalog). Output, all committed:

  color.onnx           colour classifier: histogram (N, 216) -> colour probabilities (N, 10),
                       a multi-label MLP with sigmoid outputs, trained with binary cross-entropy
                       weighted 1/sqrt(frequency) per colour (the paper's recipe)
  object_encoder.onnx  image encoder: crop (N, 3, 32, 32) -> category probabilities (N, C)
  text_encoder.onnx    text encoder: token ids (1, 16) -> category indicator (1, C): the
                       categories each catalog word names (category, synonym, super-category,
                       function), max-pooled over the tokens; built from the catalog, not learned
  vocab.txt            the text encoder's tokens, one per line; line k is token id k
  golden.json          inputs and onnxruntime outputs of every model, for the Rust tests
  manifest.toml        the contract's parameters and the SHA-256 of every file above

Everything is seeded: the same dataset gives the same bytes. numpy and onnx only; CPU.
"""

import argparse
import json
import pathlib
import tomllib

import numpy as np
import onnx
import onnxruntime as ort
from onnx import TensorProto, helper, numpy_helper

from grounding_manifest import sha256, write_manifest

MAX_TOKENS = 16
OPSET = 17


class Adam:
    def __init__(self, params, lr):
        self.params, self.lr, self.t = params, lr, 0
        self.m = [np.zeros_like(p) for p in params]
        self.v = [np.zeros_like(p) for p in params]

    def step(self, grads):
        self.t += 1
        for p, g, m, v in zip(self.params, grads, self.m, self.v):
            m *= 0.9
            m += 0.1 * g
            v *= 0.999
            v += 0.001 * g * g
            mh = m / (1 - 0.9**self.t)
            vh = v / (1 - 0.999**self.t)
            p -= self.lr * mh / (np.sqrt(vh) + 1e-8)


def init_mlp(rng, sizes):
    params = []
    for a, b in zip(sizes[:-1], sizes[1:]):
        params.append((rng.standard_normal((a, b)) * np.sqrt(2.0 / a)).astype(np.float32))
        params.append(np.zeros(b, np.float32))
    return params


def forward(params, x):
    """Hidden activations and the output logits of a ReLU MLP."""
    acts = [x]
    for k in range(0, len(params) - 2, 2):
        x = np.maximum(x @ params[k] + params[k + 1], 0.0)
        acts.append(x)
    return acts, x @ params[-2] + params[-1]


def backward(params, acts, dlogits):
    grads = [None] * len(params)
    d = dlogits
    for k in range(len(params) - 2, -1, -2):
        grads[k] = acts[k // 2].T @ d
        grads[k + 1] = d.sum(0)
        if k > 0:
            d = (d @ params[k].T) * (acts[k // 2] > 0)
    return grads


def train(rng, x, loss_grad, sizes, epochs, lr, batch, augment=None):
    params = init_mlp(rng, sizes)
    opt = Adam(params, lr)
    n = len(x)
    for epoch in range(epochs):
        order = rng.permutation(n)
        for s in range(0, n, batch):
            idx = order[s : s + batch]
            xb = x[idx] if augment is None else augment(rng, x[idx])
            acts, logits = forward(params, xb)
            opt.step(backward(params, acts, loss_grad(logits, idx) / len(idx)))
        opt.lr = lr * 0.5 * (1 + np.cos(np.pi * (epoch + 1) / epochs))
    return params


def mlp_graph(name, params, input_name, input_shape, output_name, head):
    """ONNX graph of a ReLU MLP with a softmax or sigmoid head; inputs come normalised (contract)."""
    x = helper.make_tensor_value_info(input_name, TensorProto.FLOAT, input_shape)
    nodes, inits = [], []
    cur = input_name
    if len(input_shape) > 2:
        nodes.append(helper.make_node("Flatten", [cur], ["flat"], axis=1))
        cur = "flat"
    for k in range(0, len(params), 2):
        w, b = f"w{k // 2}", f"b{k // 2}"
        inits += [numpy_helper.from_array(params[k], w), numpy_helper.from_array(params[k + 1], b)]
        out = f"h{k // 2}"
        nodes.append(helper.make_node("Gemm", [cur, w, b], [out]))
        cur = out
        if k + 2 < len(params):
            nodes.append(helper.make_node("Relu", [cur], [cur + "r"]))
            cur += "r"
    if head == "softmax":
        nodes.append(helper.make_node("Softmax", [cur], [output_name], axis=1))
    else:
        nodes.append(helper.make_node("Sigmoid", [cur], [output_name]))
    y = helper.make_tensor_value_info(output_name, TensorProto.FLOAT, ["N", params[-1].shape[0]])
    graph = helper.make_graph(nodes, name, [x], [y], inits)
    return graph


def save_model(graph, path):
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)], producer_name="igrasp")
    model.ir_version = 8
    onnx.checker.check_model(model)
    path.write_bytes(model.SerializeToString())


def vocabulary(catalog, categories):
    """Token -> set of category indices it names."""
    names = {}
    for e in catalog["object"]:
        c = categories.index(e["category"])
        for word in [e["category"], e["super_category"], *e["synonyms"], *e["functions"]]:
            names.setdefault(word, set()).add(c)
    return names


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dataset", type=pathlib.Path)
    ap.add_argument("--out", type=pathlib.Path, default=pathlib.Path("models/synthetic"))
    ap.add_argument("--catalog", type=pathlib.Path, default=pathlib.Path("sim/catalog.toml"))
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    meta = json.loads((args.dataset / "meta.json").read_text())
    categories, colors = meta["categories"], meta["colors"]
    crops = np.load(args.dataset / "crops.npy")
    hists = np.load(args.dataset / "histograms.npy")
    cats = np.load(args.dataset / "categories.npy")
    hot = np.load(args.dataset / "colors.npy")
    n = len(cats)
    order = rng.permutation(n)
    held = order[: n // 10]
    fit = order[n // 10 :]
    args.out.mkdir(parents=True, exist_ok=True)

    # Colour: multi-label, class weights 1/sqrt(frequency), normalised to mean 1.
    freq = hot[fit].mean(0) + 1e-3
    weight = 1.0 / np.sqrt(freq)
    weight /= weight.mean()
    hx = hists[fit] * 10.0  # a histogram of one bin is 1; scale so the MLP starts in range
    hy = hot[fit]

    def color_grad(logits, idx):
        p = 1.0 / (1.0 + np.exp(-logits))
        return (p - hy[idx]) * weight

    cparams = train(rng, hx, color_grad, [216, 32, 10], epochs=60, lr=3e-3, batch=128)
    # The x10 input scale is folded into the first layer so the model takes the plain histogram.
    cparams[0] = (cparams[0] * 10.0).astype(np.float32)
    save_model(mlp_graph("color", cparams, "histogram", ["N", 216], "color_prob", "sigmoid"), args.out / "color.onnx")

    # Object encoder: softmax over categories, crops normalised per channel (the manifest's mean/std).
    mean = crops[fit].mean(axis=(0, 2, 3)).astype(np.float32)
    std = (crops[fit].std(axis=(0, 2, 3)) + 1e-3).astype(np.float32)
    norm = ((crops - mean[None, :, None, None]) / std[None, :, None, None]).astype(np.float32)
    ox = norm[fit].reshape(len(fit), -1)
    oy = cats[fit]

    def augment(rng, xb):
        # The crop's axis has no sign: half the batch turned 180 degrees, a quarter mirrored.
        b = xb.reshape(-1, 3, 32, 32).copy()
        turn = rng.random(len(b)) < 0.5
        b[turn] = b[turn][:, :, ::-1, ::-1]
        flip = rng.random(len(b)) < 0.25
        b[flip] = b[flip][:, :, ::-1, :]
        return b.reshape(len(b), -1)

    def object_grad(logits, idx):
        z = logits - logits.max(1, keepdims=True)
        p = np.exp(z)
        p /= p.sum(1, keepdims=True)
        p[np.arange(len(idx)), oy[idx]] -= 1.0
        return p

    oparams = train(rng, ox, object_grad, [3 * 32 * 32, 128, len(categories)], epochs=40, lr=1e-3, batch=128, augment=augment)
    save_model(mlp_graph("object_encoder", oparams, "crops", ["N", 3, 32, 32], "embedding", "softmax"), args.out / "object_encoder.onnx")

    # Text encoder: a table from the catalog, gathered and max-pooled.
    catalog = tomllib.loads(args.catalog.read_text())
    names = vocabulary(catalog, categories)
    tokens = ["[unk]"] + sorted(names)
    table = np.zeros((len(tokens), len(categories)), np.float32)
    for k, t in enumerate(tokens[1:], start=1):
        table[k, sorted(names[t])] = 1.0
    (args.out / "vocab.txt").write_text("\n".join(tokens) + "\n")
    graph = helper.make_graph(
        [
            helper.make_node("Gather", ["table", "tokens"], ["rows"], axis=0),
            helper.make_node("ReduceMax", ["rows"], ["embedding"], axes=[1], keepdims=0),
        ],
        "text_encoder",
        [helper.make_tensor_value_info("tokens", TensorProto.INT64, [1, MAX_TOKENS])],
        [helper.make_tensor_value_info("embedding", TensorProto.FLOAT, [1, len(categories)])],
        [numpy_helper.from_array(table, "table")],
    )
    save_model(graph, args.out / "text_encoder.onnx")

    # Held-out accuracy, through onnxruntime.
    def run(file, feed):
        s = ort.InferenceSession(str(args.out / file), providers=["CPUExecutionProvider"])
        return s.run(None, feed)[0]

    cp = run("color.onnx", {"histogram": hists[held]})
    single = hot[held].sum(1) == 1
    color_top1 = float((cp[single].argmax(1) == hot[held][single].argmax(1)).mean())
    op = run("object_encoder.onnx", {"crops": norm[held]})
    category_top1 = float((op.argmax(1) == cats[held]).mean())
    print(f"held-out: colour top-1 {color_top1:.3f} (single-coloured), category top-1 {category_top1:.3f}, {len(held)} objects")

    # Golden vectors: the first four held-out objects and two token rows.
    g = held[:4]
    ids = np.zeros((1, MAX_TOKENS), np.int64)
    ids[0, :3] = [tokens.index("apple"), tokens.index("drink"), 0]
    golden = {
        "color": {"input": hists[g].tolist(), "output": run("color.onnx", {"histogram": hists[g]}).tolist()},
        "object_encoder": {"input": norm[g].tolist(), "output": run("object_encoder.onnx", {"crops": norm[g]}).tolist()},
        "text_encoder": {"input": ids.tolist(), "output": run("text_encoder.onnx", {"tokens": ids}).tolist()},
    }
    (args.out / "golden.json").write_text(json.dumps(golden))

    write_manifest(
        args.out,
        "synthetic",
        categories,
        {
            "color": {"file": "color.onnx", "input": "histogram", "output": "color_prob"},
            "image_encoder": {
                "file": "object_encoder.onnx",
                "input": "crops",
                "output": "embedding",
                "crop": "aligned_metric",
                "crop_px": 32,
                "window_m": meta["window_m"],
                "mean": [float(m) for m in mean],
                "std": [float(s) for s in std],
            },
            "text_encoder": {
                "file": "text_encoder.onnx",
                "input": "tokens",
                "output": "embedding",
                "max_tokens": MAX_TOKENS,
                "tokenizer": "words",
                "vocab": "vocab.txt",
            },
            # The image embedding is category probabilities, the text's an indicator of the
            # named categories: their dot product is the probability that the object is one.
            "similarity": {"kind": "dot"},
        },
        comment=f"Written by tools/train_grounding_models.py. Held-out accuracy when trained: "
        f"colour top-1 {color_top1:.3f}, category top-1 {category_top1:.3f}.",
    )
    for f in ["color.onnx", "object_encoder.onnx", "text_encoder.onnx", "vocab.txt"]:
        print(f"{sha256(args.out / f)}  {args.out / f}")


if __name__ == "__main__":
    main()
