#!/usr/bin/env python3
"""Writes the fuzz seed corpora (fuzz/corpus/<target>/seed-*) from the shared data.

Small crops of real depth maps (Middlebury 2014 disparity, TUM RGB-D Kinect depth) in each
decoder's format, the Cornell box OBJ, and small hand-built OBJ/glTF files that use what
the loaders support (groups without materials, quads, negative indices, node hierarchies,
indexed and strip primitives, GLB and data URIs). Standard library only.

    SAO_DATA_DIR=/work/shared/data python3 fuzz/make_seeds.py
"""
import base64, json, os, struct, sys, zlib

DATA = os.environ.get("SAO_DATA_DIR", "../shared/data")
OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus")


def put(target, name, data):
    d = os.path.join(OUT, target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, "seed-" + name), "wb") as f:
        f.write(data)


def read_pfm(path):
    with open(path, "rb") as f:
        raw = f.read()
    parts = raw.split(b"\n", 3)
    w, h = map(int, parts[1].split())
    scale = float(parts[2])
    fmt = "<" if scale < 0 else ">"
    vals = struct.unpack(f"{fmt}{w * h}f", parts[3][: 4 * w * h])
    rows = [vals[(h - 1 - y) * w : (h - y) * w] for y in range(h)]  # top row first
    return rows


def read_png16(path):
    """Greyscale 16-bit, non-interlaced PNG to rows of ints."""
    with open(path, "rb") as f:
        raw = f.read()
    pos, idat, w = 8, b"", 0
    while pos < len(raw):
        n, kind = struct.unpack(">I4s", raw[pos : pos + 8])
        body = raw[pos + 8 : pos + 8 + n]
        if kind == b"IHDR":
            w, h, depth, colour = struct.unpack(">IIBB", body[:10])
            assert depth == 16 and colour == 0
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    data, bpp, stride = zlib.decompress(idat), 2, 2 * w
    rows, prev = [], bytearray(stride)
    for y in range(h):
        f, line = data[y * (stride + 1)], bytearray(data[y * (stride + 1) + 1 : (y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b, c = prev[i], prev[i - bpp] if i >= bpp else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(struct.unpack(f">{w}H", bytes(line)))
        prev = line
    return rows


def crop(rows, x, y, w, h):
    return [list(r[x : x + w]) for r in rows[y : y + h]]


def pfm(rows, little=True):
    h, w = len(rows), len(rows[0])
    fmt = "<" if little else ">"
    body = b"".join(struct.pack(f"{fmt}{w}f", *r) for r in reversed(rows))
    return b"Pf\n%d %d\n%s\n" % (w, h, b"-1.0" if little else b"1.0") + body


def npy(rows, descr, code, fortran=False):
    h, w = len(rows), len(rows[0])
    header = "{'descr': '%s', 'fortran_order': %s, 'shape': (%d, %d), }" % (descr, fortran, h, w)
    header += " " * (63 - (10 + len(header)) % 64) + "\n"
    order = [rows[y][x] for x in range(w) for y in range(h)] if fortran else [v for r in rows for v in r]
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode() + struct.pack(
        descr[0] + code * len(order), *order
    )


def png16(rows):
    h, w = len(rows), len(rows[0])
    raw = b"".join(b"\x00" + struct.pack(f">{w}H", *r) for r in rows)

    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))

    ihdr = struct.pack(">IIBBBBB", w, h, 16, 0, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b"")


def exr(rows, channel="Z", compression=0, half=False):
    """Scanline EXR, one channel; compression 0 = none, 2 = ZIPS (one line per block)."""
    h, w = len(rows), len(rows[0])

    def attr(name, kind, value):
        return name.encode() + b"\0" + kind.encode() + b"\0" + struct.pack("<i", len(value)) + value

    ptype = 1 if half else 2
    chlist = channel.encode() + b"\0" + struct.pack("<iB3xii", ptype, 0, 1, 1) + b"\0"
    box = struct.pack("<iiii", 0, 0, w - 1, h - 1)
    header = b"v/1\x01" + struct.pack("<I", 2)
    header += attr("channels", "chlist", chlist)
    header += attr("compression", "compression", bytes([compression]))
    header += attr("dataWindow", "box2i", box) + attr("displayWindow", "box2i", box)
    header += attr("lineOrder", "lineOrder", b"\0")
    header += attr("pixelAspectRatio", "float", struct.pack("<f", 1.0))
    header += attr("screenWindowCenter", "v2f", struct.pack("<ff", 0, 0))
    header += attr("screenWindowWidth", "float", struct.pack("<f", 1.0)) + b"\0"
    chunks = []
    for y, r in enumerate(rows):
        line = struct.pack(f"<{w}e" if half else f"<{w}f", *r)
        if compression == 2:
            t = line[0::2] + line[1::2]
            d = bytes([t[0]] + [(t[i] - t[i - 1] + 128) & 255 for i in range(1, len(t))])
            z = zlib.compress(d, 9)
            line = z if len(z) < len(line) else line
        chunks.append(struct.pack("<ii", y, len(line)) + line)
    offset = len(header) + 8 * h
    table = b""
    for c in chunks:
        table += struct.pack("<Q", offset)
        offset += len(c)
    return header + table + b"".join(chunks)


def obj_seeds():
    with open(os.path.join(DATA, "cornell_box/cornell_box.obj"), "rb") as f:
        put("scene_obj", "cornell_box.obj", f.read())
    groups = (
        b"# groups without materials, quads, a pentagon, negative indices\n"
        b"o square\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n"
        b"g pentagon\nv 0 0 1\nv 1 0 1\nv 1.5 1 1\nv 0.5 1.5 1\nv -0.5 1 1\nf -5 -4 -3 -2 -1\n"
        b"g skip\nvt 0 0\nvn 0 0 1\nf 1/1/1 2/1/1 3/1/1\n"
        b"usemtl none\ng tri\nf 1//1 3//1 -1//1\nl 1 2\np 3\n"
    )
    put("scene_obj", "groups.obj", groups)


def gltf_seeds():
    pos = struct.pack("<12f", 0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0.5)
    idx = struct.pack("<6H", 0, 1, 2, 2, 1, 3)
    buf = pos + idx
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [
            {"name": "root", "translation": [0, 1, 0], "children": [1, 2], "mesh": 0},
            {"name": "child", "scale": [2, 2, 2], "mesh": 1},
            {"name": "skip", "matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 3, 0, 0, 1], "mesh": 0},
        ],
        "meshes": [
            {"name": "quad", "primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]},
            {"name": "strip", "primitives": [{"attributes": {"POSITION": 0}, "mode": 5}, {"attributes": {"POSITION": 0}, "mode": 6}]},
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0.5]},
            {"bufferView": 1, "componentType": 5123, "count": 6, "type": "SCALAR"},
        ],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48}, {"buffer": 0, "byteOffset": 48, "byteLength": 12}],
        "buffers": [{"byteLength": len(buf)}],
    }
    inline = json.loads(json.dumps(doc))
    inline["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(buf).decode()
    put("scene_gltf", "inline.gltf", json.dumps(inline).encode())
    text = json.dumps(doc, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 4)
    bin_ = buf + b"\0" * (-len(buf) % 4)
    glb = struct.pack("<I", len(text)) + b"JSON" + text + struct.pack("<I", len(bin_)) + b"BIN\0" + bin_
    put("scene_gltf", "hierarchy.glb", b"glTF" + struct.pack("<II", 2, 12 + len(glb)) + glb)


def camera_seeds():
    cams = {
        "fovy-linear.json": {"fovy": 60, "near": 0.1, "far": "inf", "depth": "linear", "depth_scale": 0.0002},
        "intrinsics-tum.json": {"intrinsics": [525, 525, 319.5, 239.5], "depth": "linear", "depth_scale": 0.0002},
        "matrix-window.json": {"matrix": [[1.3, 0, 0, 0], [0, 1.7, 0, 0], [0, 0, -1, -0.1], [0, 0, -1, 0]], "clip": "zero-to-one", "depth": "window"},
        "ortho-distance.json": {"ortho_height": 10, "near": 0.1, "far": 100, "depth": "distance"},
        "disparity-middlebury.json": {"intrinsics": [1038.018, 1038.018, 322.037, 243.393], "depth": "disparity", "baseline": 0.176252, "doffs": 53.271},
        "scene-camera.json": {"eye": [0, 1.5, 5.6], "target": [0, 1, 0], "fov_y_degrees": 65, "depth": "window-reversed", "near": 0.1, "far": 100},
    }
    for name, cam in cams.items():
        put("camera_json", name, json.dumps(cam).encode())
    for scene in ["Adirondack", "Motorcycle"]:
        with open(os.path.join(DATA, "middlebury2014_Q", scene, "calib.txt"), "rb") as f:
            put("calib_txt", scene.lower() + "-calib.txt", f.read())


def main():
    mb = read_pfm(os.path.join(DATA, "middlebury2014_Q/Adirondack/disp0GT.pfm"))
    tum = read_png16(os.path.join(DATA, "tum_rgbd/TUM_depth.png"))
    disp = crop(mb, 300, 200, 24, 16)  # Middlebury disparity, with unknowns (inf)
    disp[3][5] = float("inf")
    kinect = crop(tum, 300, 200, 24, 16)  # Kinect depth / 5000 m, with holes (0)
    put("decode_pfm", "middlebury-le.pfm", pfm(disp))
    put("decode_pfm", "middlebury-be.pfm", pfm(crop(disp, 0, 0, 8, 6), little=False))
    put("decode_npy", "middlebury-f4.npy", npy(disp, "<f4", "f"))
    put("decode_npy", "middlebury-f8-fortran.npy", npy(crop(disp, 0, 0, 8, 6), ">f8", "d", fortran=True))
    put("decode_npy", "tum-u2.npy", npy(kinect, "<u2", "H"))
    put("decode_png", "tum-16.png", png16(kinect))
    with open(os.path.join(DATA, "middlebury2014_Q/Adirondack/mask0nocc.png"), "rb") as f:
        mask = f.read()
    if len(mask) <= 16 << 10:
        put("decode_png", "middlebury-mask-8bit.png", mask)  # 8-bit: refused as depth
    put("decode_exr", "middlebury-f32.exr", exr(disp))
    put("decode_exr", "tum-zips.exr", exr([[float(v) for v in r] for r in kinect], compression=2))
    put("decode_exr", "tum-f16-R.exr", exr([[v / 5000 for v in r] for r in crop(kinect, 0, 0, 8, 6)], "R", half=True))
    obj_seeds()
    gltf_seeds()
    camera_seeds()


if __name__ == "__main__":
    sys.exit(main())
