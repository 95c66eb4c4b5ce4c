"""An OpenIGTLink client for the edge's tests, built on pyigtl (PyPI) and crcmod.

raw HOST PORT: reads every message until the server closes; checks each header's CRC-64 with
crcmod; decodes TRANSFORM, IMAGE and STRING with pyigtl's own classes and STATUS by the
protocol's layout; prints one JSON object per message.
client HOST PORT DEVICE: pyigtl's OpenIGTLinkClient, as an application would use it; prints the
last DEVICE message it received once the stream has gone quiet.
"""
import json
import socket
import struct
import sys
import time

import crcmod
import numpy as np
import pyigtl
from pyigtl.messages import MessageBase

CRC64 = crcmod.mkCrcFun(0x142F0E1EBA9EA3693, rev=False, initCrc=0, xorOut=0)


def describe(message, kind, crc_ok):
    out = {"type": kind, "device": message.device_name, "timestamp": message.timestamp, "crc_ok": crc_ok}
    if kind == "TRANSFORM":
        out["matrix"] = np.asarray(message.matrix, dtype=float).tolist()
    elif kind == "STRING":
        out["string"] = message.string
    elif kind == "IMAGE":
        out["ijk_to_world"] = np.asarray(message.ijk_to_world_matrix, dtype=float).tolist()
        image = np.asarray(message.image)
        out["shape"] = list(image.shape)
        out["pixel_sum"] = int(image.astype(np.int64).sum())
        out["first_row"] = image.reshape(-1)[: image.shape[-1]].astype(int).tolist()
    return out


def read_exact(sock, n):
    data = b""
    while len(data) < n:
        chunk = sock.recv(n - len(data))
        if not chunk:
            return None
        data += chunk
    return data


def raw(host, port):
    sock = socket.create_connection((host, port), timeout=20)
    while True:
        header = read_exact(sock, MessageBase.IGTL_HEADER_SIZE)
        if header is None:
            break
        fields = MessageBase.parse_header(header)
        body = read_exact(sock, fields["body_size"])
        if body is None:
            print(json.dumps({"error": "body cut short"}))
            break
        crc = struct.unpack(">Q", header[50:58])[0]
        kind = fields["message_type"]
        if kind == "STATUS":
            ext = struct.unpack(">HHII", body[:12])[0]
            code, subcode = struct.unpack(">Hq", body[ext : ext + 10])
            name = body[ext + 10 : ext + 30].rstrip(b"\0").decode()
            text = body[ext + 30 :].split(b"\0")[0].decode()
            print(json.dumps({"type": kind, "device": fields["device_name"], "crc_ok": CRC64(body) == crc, "code": code, "subcode": subcode, "name": name, "text": text}))
            continue
        message = MessageBase.create_message(kind)
        message.unpack(fields, body)
        print(json.dumps(describe(message, kind, CRC64(body) == crc)))


def client(host, port, device):
    c = pyigtl.OpenIGTLinkClient(host=host, port=port)
    begun = time.time()
    latest, last_change = None, time.time()
    while time.time() - begun < 30:
        message = c.wait_for_message(device, timeout=0.2)
        if message is not None:
            latest, last_change = message, time.time()
        elif latest is not None and time.time() - last_change > 1.5:
            break  # the stream has ended
    c.stop()
    print(json.dumps(describe(latest, latest.message_type, True) if latest else {"error": "no " + device}))


if __name__ == "__main__":
    mode, host, port = sys.argv[1], sys.argv[2], int(sys.argv[3])
    raw(host, port) if mode == "raw" else client(host, port, sys.argv[4])
