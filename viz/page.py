"""Light replay pages: each mesh once per page, the whole scene gzip-compressed.

meshcat's static page (``Visualizer.static_html``) embeds every recorded command as its
own base64 msgpack blob, so an arm's meshes come once per run and again per ghost (a
three-planner Panda page was 51 MB). :func:`light_page` rewrites that page:

- every large value of a command (>= ``SHARED_MIN`` bytes: a .dae/.obj text, .stl
  bytes, a texture, a long point array) is replaced by ``{"pmke_shared": i}``, an
  index into one table that holds each distinct value once;
- the table and the commands are packed into one gzip blob, embedded as a ``data:`` URL.

A short script in the page inflates the blob with the browser's ``DecompressionStream``
(Chrome 80, Firefox 113, Safari 16.4 or later), hands the commands to meshcat's viewer in
their recorded order, and puts each shared value back into its command before meshcat's
loaders see it (a typed array as a copy: three.js scales keyframe times in place). A
.dae/.obj object is parsed once, its other uses are clones sharing its geometry. The page
is still one offline file. :func:`page_commands` decodes a page the same way, for checks.
"""

from __future__ import annotations

import base64
import gzip
import re
import struct
from typing import Any

import numpy as np
import umsgpack

SHARED_MIN = 1024  # bytes: smaller values are cheaper inline than as a reference
_TEXT, _BYTES = 0, 1  # kinds of shared values; any other kind is a msgpack typed-array ext code
_TYPED = {0x11: np.int8, 0x12: np.uint8, 0x13: np.int16, 0x14: np.uint16, 0x15: np.int32, 0x16: np.uint32,
          0x17: np.float32, 0x18: np.float64}  # meshcat's (msgpack-lite's) typed-array ext codes

# One command of meshcat's static page, as its server writes it (meshcat.servers.zmqserver.create_command).
_COMMAND = re.compile(r'\s*fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]*)"\)\s*'
                      r'\.then\(res => res\.arrayBuffer\(\)\)\s*'
                      r'\.then\(buffer => viewer\.handle_command_bytearray\(new Uint8Array\(buffer\)\)\);')
_SCENE = re.compile(r'fetch\("data:application/gzip;base64,([A-Za-z0-9+/=]*)"\)')

# Runs in the template's script, where meshcat's `viewer` is defined. Blob layout (little-endian):
# u32 n, n x (u8 kind, u32 size, bytes) shared values; u32 m, m x (u32 size, msgpack bytes) commands.
_LOADER = """
fetch("data:application/gzip;base64,@BLOB@")
  .then(res => new Response(res.body.pipeThrough(new DecompressionStream("gzip"))).arrayBuffer())
  .then(buffer => {
    const TYPED = {17: Int8Array, 18: Uint8Array, 19: Int16Array, 20: Uint16Array, 21: Int32Array,
                   22: Uint32Array, 23: Float32Array, 24: Float64Array};
    const view = new DataView(buffer), text = new TextDecoder();
    let at = 0;
    const u32 = () => { at += 4; return view.getUint32(at - 4, true); };
    const take = n => { at += n; return buffer.slice(at - n, at); };
    const shared = [];
    for (let i = 0, n = u32(); i < n; i++) {
      const kind = view.getUint8(at++), bytes = take(u32());
      shared.push(kind === 0 ? text.decode(bytes) : new (TYPED[kind] || Uint8Array)(bytes));
    }
    const fill = x => {
      for (const k in x) {
        const v = x[k];
        if (v === null || typeof v !== "object" || ArrayBuffer.isView(v)) continue;
        if (v.pmke_shared === undefined) { fill(v); continue; }
        const s = shared[v.pmke_shared];
        x[k] = ArrayBuffer.isView(s) ? s.slice() : s;
      }
    };
    // A .dae/.obj object is parsed once: its next uses are clones sharing its geometry and materials
    // (meshcat ignores a command's own materials for these, so the picture is the same).
    const made = {}, handle = viewer.handle_command.bind(viewer);
    viewer.handle_command = cmd => {
      const o = cmd.type === "set_object" ? cmd.object.object : undefined;
      const ref = o && o.type === "_meshfile_object" && o.data ? o.data.pmke_shared : undefined;
      fill(cmd);
      if (ref === undefined) return handle(cmd);
      const key = ref + ":" + o.matrix, path = cmd.path.split("/").filter(p => p.length > 0);
      if (made[key] === undefined) {
        handle(cmd);
        made[key] = viewer.scene_tree.find(path.concat(["<object>"])).object;
      } else {
        viewer.set_object(path, made[key].clone());
        viewer.set_dirty();
      }
    };
    for (let i = 0, n = u32(); i < n; i++) {
      const bytes = new Uint8Array(take(u32()));
      try { viewer.handle_command_bytearray(bytes); } catch (err) { console.error(err); }  // as meshcat's own page
    }
  })
  .catch(err => {
    const note = document.createElement("div");
    note.style = "position:absolute;left:8px;bottom:8px;color:#b00;font:13px sans-serif";
    note.textContent = "pmke: cannot unpack the scene (" + err + "); it needs a browser with DecompressionStream";
    document.body.appendChild(note);
  });
"""


def light_page(page: str) -> str:
    """meshcat's static ``page`` with each large value held once and the scene gzip-compressed (module doc)."""
    found = list(_COMMAND.finditer(page))
    if not found:
        return page
    table: dict[tuple[int, bytes], int] = {}
    commands = []
    for m in found:
        cmd = umsgpack.unpackb(base64.b64decode(m.group(1)))
        commands.append(umsgpack.packb(_share(cmd, table)))
    # Level 6: within 1 % of level 9's size on mesh text, three times faster.
    blob = gzip.compress(_pack(list(table), commands), compresslevel=6, mtime=0)
    loader = _LOADER.replace("@BLOB@", base64.b64encode(blob).decode("ascii"))
    return page[: found[0].start()] + loader + page[found[-1].end():]


def scene_payload(page: str) -> bytes:
    """The inflated blob of a light page: its shared values and commands (empty for any other page)."""
    scene = _SCENE.search(page)
    return gzip.decompress(base64.b64decode(scene.group(1))) if scene else b""


def page_commands(page: str) -> list[dict[str, Any]]:
    """The meshcat commands of a page, as the browser gets them (typed arrays as numpy arrays)."""
    handlers = {code: (lambda e, t=t: np.frombuffer(e.data, t)) for code, t in _TYPED.items()}
    payload = scene_payload(page)
    if not payload:  # a page straight from meshcat
        return [umsgpack.unpackb(base64.b64decode(m.group(1)), ext_handlers=handlers) for m in _COMMAND.finditer(page)]
    shared, commands = _unpack(payload)
    values = [data.decode("utf-8") if kind == _TEXT else data if kind == _BYTES
              else np.frombuffer(data, _TYPED.get(kind, np.uint8)) for kind, data in shared]
    return [_restore(umsgpack.unpackb(c, ext_handlers=handlers), values) for c in commands]


def _share(x: Any, table: dict[tuple[int, bytes], int]) -> Any:
    """``x`` with every large string, bytes or typed array replaced by a reference into ``table``."""
    if isinstance(x, dict):
        return {k: _share(v, table) for k, v in x.items()}
    if isinstance(x, list):
        return [_share(v, table) for v in x]
    if isinstance(x, str):
        key = (_TEXT, x.encode("utf-8"))
    elif isinstance(x, bytes):
        key = (_BYTES, x)
    elif isinstance(x, umsgpack.Ext) and x.type in _TYPED:
        key = (x.type, x.data)
    else:
        return x
    if len(key[1]) < SHARED_MIN:
        return x
    return {"pmke_shared": table.setdefault(key, len(table))}


def _restore(x: Any, values: list[Any]) -> Any:
    if isinstance(x, dict):
        return values[x["pmke_shared"]] if set(x) == {"pmke_shared"} else {k: _restore(v, values) for k, v in x.items()}
    if isinstance(x, list):
        return [_restore(v, values) for v in x]
    return x


def _pack(shared: list[tuple[int, bytes]], commands: list[bytes]) -> bytes:
    parts = [struct.pack("<I", len(shared))]
    for kind, data in shared:
        parts += [struct.pack("<BI", kind, len(data)), data]
    parts.append(struct.pack("<I", len(commands)))
    for c in commands:
        parts += [struct.pack("<I", len(c)), c]
    return b"".join(parts)


def _unpack(blob: bytes) -> tuple[list[tuple[int, bytes]], list[bytes]]:
    at = 0

    def take(fmt: str) -> tuple:
        nonlocal at
        at += struct.calcsize(fmt)
        return struct.unpack_from(fmt, blob, at - struct.calcsize(fmt))

    shared = []
    for _ in range(take("<I")[0]):
        kind, size = take("<BI")
        shared.append((kind, blob[at:at + size]))
        at += size
    commands = []
    for _ in range(take("<I")[0]):
        (size,) = take("<I")
        commands.append(blob[at:at + size])
        at += size
    return shared, commands
