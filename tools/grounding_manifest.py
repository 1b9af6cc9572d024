"""The grounding backend's manifest.toml (docs/perception.md: the ONNX contract), shared by the scripts that
make backends: train_grounding_models.py (synthetic), make_tiny_clip.py and export_clip.py (clip).
"""

import hashlib
import json
import pathlib

CONTRACT = 1
COLORS = ["white", "black", "red", "blue", "green", "brown", "yellow", "gray", "pink", "orange"]


def sha256(path: pathlib.Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _value(v):
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    return repr(float(v)) if isinstance(v, float) else str(v)


def write_manifest(out: pathlib.Path, backend: str, categories, sections: dict, comment: str = ""):
    """Writes out/manifest.toml. `sections` maps a section name to its keys; a key `file`,
    `vocab` or `merges` names a file in `out`, and its SHA-256 is added beside it."""
    lines = [
        f"# The {backend} grounding backend (docs/perception.md: the ONNX contract). Every file is checked",
        "# against its SHA-256 when perception loads it.",
    ]
    if comment:
        lines += [f"# {line}" for line in comment.splitlines()]
    lines += [
        f"backend = {_value(backend)}",
        f"contract = {CONTRACT}",
        f"categories = {_value(list(categories))}",
        f"colors = {_value(COLORS)}",
    ]
    for name, keys in sections.items():
        lines += ["", f"[{name}]"]
        for k, v in keys.items():
            lines.append(f"{k} = {_value(v)}")
            if k == "file":
                lines.append(f"sha256 = {_value(sha256(out / v))}")
            elif k in ("vocab", "merges"):
                lines.append(f"{k}_sha256 = {_value(sha256(out / v))}")
    (out / "manifest.toml").write_text("\n".join(lines) + "\n")
