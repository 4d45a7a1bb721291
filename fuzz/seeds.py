#!/usr/bin/env python3
"""Writes small seed inputs for the fuzz targets whose real files (checkpoints, archives) are megabytes:
libFuzzer mutates inputs up to the largest seed, so large seeds make every execution slow. Standard
library only. Usage: seeds.py CORPUS_ROOT"""
import io, json, struct, sys, zipfile
from pathlib import Path

root = Path(sys.argv[1])


def npy(shape, values, descr="<f4", fmt="f"):
    header = "{'descr': '%s', 'fortran_order': False, 'shape': (%s), }" % (
        descr, "".join(f"{d}," for d in shape))
    header += " " * (63 - (10 + len(header)) % 64) + "\n"
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode() + struct.pack(
        f"<{len(values)}{fmt}", *values)


def write(target, name, data):
    (root / target).mkdir(parents=True, exist_ok=True)
    (root / target / name).write_bytes(data)


# A state dict {'w': float32 (2, 3), 'b': float64 (3,)} as torch.save writes it (protocol 2).
def state_dict_pickle():
    p = b"\x80\x02ccollections\nOrderedDict\nq\x00)R("
    for name, kind, key, numel, shape in [("w", "FloatStorage", "0", 6, (2, 3)),
                                          ("b", "DoubleStorage", "1", 3, (3,))]:
        p += b"X" + struct.pack("<I", len(name)) + name.encode()
        p += b"ctorch._utils\n_rebuild_tensor_v2\n((X\x07\x00\x00\x00storage"
        p += f"ctorch\n{kind}\n".encode() + b"X" + struct.pack("<I", len(key)) + key.encode()
        p += b"X\x03\x00\x00\x00cpuK" + bytes([numel]) + b"tQK\x00"
        p += b"K" + b"K".join(bytes([d]) for d in shape) + (b"\x86" if len(shape) == 2 else b"\x85")
        strides = (shape[1], 1) if len(shape) == 2 else (1,)
        p += b"K" + b"K".join(bytes([s]) for s in strides) + (b"\x86" if len(shape) == 2 else b"\x85")
        p += b"\x89h\x00)Rtq\x01R"
    return p + b"u}b."


def pt():
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_STORED) as z:
        z.writestr("archive/data.pkl", state_dict_pickle())
        z.writestr("archive/byteorder", "little")
        z.writestr("archive/data/0", struct.pack("<6f", *range(6)))
        z.writestr("archive/data/1", struct.pack("<3d", 1, 2, 3))
        z.writestr("archive/version", "3\n")
    return out.getvalue()


def safetensors():
    header = {"__metadata__": {"format": "pt"},
              "w": {"dtype": "F32", "shape": [2, 3], "data_offsets": [0, 24]},
              "h": {"dtype": "F16", "shape": [2], "data_offsets": [24, 28]}}
    text = json.dumps(header).encode()
    text += b" " * (-len(text) % 8)
    return struct.pack("<Q", len(text)) + text + struct.pack("<6f", *range(6)) + b"\x00\x3c\x00\x40"


def npz(method):
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", method) as z:
        z.writestr("a.npy", npy((2, 3), list(range(6))))
        z.writestr("n.npy", npy((3,), [1, 2, 3], "<i8", "q"))
    return out.getvalue()


write("pickle", "state_dict.pkl", state_dict_pickle())
write("pt_read", "small.pt", pt())
write("safetensors_read", "small.safetensors", safetensors())
write("npz_read", "stored.npz", npz(zipfile.ZIP_STORED))
write("npz_read", "deflated.npz", npz(zipfile.ZIP_DEFLATED))
write("npy_read", "f4.npy", npy((2, 3), list(range(6))))
write("npy_read", "i8.npy", npy((3,), [1, 2, 3], "<i8", "q"))
write("npy_read", "b1.npy", npy((2,), [1, 0], "|b1", "B"))


def wav16(seconds):
    import math
    n = int(16000 * seconds)
    pcm = b"".join(struct.pack("<h", int(8000 * math.sin(i * 0.055) * abs(math.sin(i * 0.0006)))) for i in range(n))
    fmt = struct.pack("<HHIIHH", 1, 1, 16000, 32000, 2, 16)
    return b"RIFF" + struct.pack("<I", 36 + len(pcm)) + b"WAVEfmt " + struct.pack("<I", 16) + fmt + b"data" + \
        struct.pack("<I", len(pcm)) + pcm


def http(method, path, headers, body=b""):
    head = f"{method} {path} HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n"
    head += "".join(f"{k}: {v}\r\n" for k, v in headers)
    if body or method == "POST":
        head += f"Content-Length: {len(body)}\r\n"
    return head.encode() + b"\r\n" + body


def multipart(fields):
    b = "ohgesturefuzzboundary"
    body = b""
    for name, value, filename in fields:
        disposition = f'form-data; name="{name}"' + (f'; filename="{filename}"' if filename else "")
        body += f"--{b}\r\nContent-Disposition: {disposition}\r\n\r\n".encode() + value + b"\r\n"
    return [("Content-Type", f"multipart/form-data; boundary={b}")], body + f"--{b}--\r\n".encode()


headers, body = multipart([("audio", wav16(0.5), "speech.wav"), ("emotion", b"happy", None), ("steps", b"2", None),
                           ("format", b"json", None), ("seed", b"3", None)])
write("serve_http", "generate.http", http("POST", "/v1/generate", headers, body))
headers, body = multipart([("audio", b"not a wav", "x.wav"), ("sampler", b"ddpm", None)])
write("serve_http", "bad_wav.http", http("POST", "/v1/generate", headers, body))
write("serve_http", "health.http", http("GET", "/v1/health", []))
write("serve_http", "page.http", http("GET", "/", []))
write("serve_http", "json.http", http("POST", "/v1/generate", [("Content-Type", "application/json")], b'{"audio": 1}'))


def ws_frame(opcode, payload):
    mask = b"\x11\x22\x33\x44"
    n = len(payload)
    size = bytes([0x80 | n]) if n < 126 else bytes([0x80 | 126]) + struct.pack(">H", n)
    return bytes([0x80 | opcode]) + size + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload))


upgrade = [("Upgrade", "websocket"), ("Connection", "Upgrade"), ("Sec-WebSocket-Version", "13"),
           ("Sec-WebSocket-Key", "dGhlIHNhbXBsZSBub25jZQ==")]
start = json.dumps({"format": "i16le", "sample_rate": 16000, "emotion": "happy", "steps": 2}).encode()
speech = wav16(0.5)[44:]
handshake = "GET /v1/stream HTTP/1.1\r\nHost: localhost\r\n" + "".join(f"{k}: {v}\r\n" for k, v in upgrade) + "\r\n"
write("serve_http", "stream.http", handshake.encode() + ws_frame(1, start) + ws_frame(2, speech[:16000]) +
      ws_frame(2, speech[16000:]) + ws_frame(1, b'{"end": true}') + ws_frame(8, b""))
write("serve_http", "stream_bad_start.http", handshake.encode() + ws_frame(1, b'{"format": "f64"}'))
