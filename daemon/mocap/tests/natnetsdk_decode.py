"""Decodes NatNet frame-of-data datagrams with NaturalPoint's own depacketizer.

The reader is the frame unpacking of `NatNetClient.py` from the PyPI package natnetsdk 4.1.1
(NaturalPoint's NatNet SDK Python client, Apache-2.0), called exactly as its receive loop
calls it: the 4-byte message header is skipped and the rest goes to its private
`__unpack_mocap_data(data, packet_size, major, minor)`.

Input (stdin), one datagram per line: `MAJOR.MINOR HEX`. Output (stdout), one JSON object per
line, in input order: `{"frame": {...}}` with every field the depacketizer read, or
`{"error": "..."}` when it raised. Every float is printed as the bits of the value it holds
(IEEE single for wire f32s, double for the timestamp and for residuals, which it scales by
1000 into millimetres), so the comparison on the Rust side is exact. Counts and bytes it
consumed are printed too; `end_of_data` is the i32 after what it consumed (it does not read
that marker itself), or null if the datagram ends there.

Used by daemon/mocap/tests/natnetsdk.rs; runs with the python in $BILBO_NATNETSDK_PYTHON.
"""

import contextlib
import io
import json
import struct
import sys

from natnetsdk.NatNetClient import NatNetClient


def f32(v):
    return struct.unpack("<I", struct.pack("<f", v))[0]


def f64(v):
    return struct.unpack("<Q", struct.pack("<d", v))[0]


def vec(v):
    return [f32(c) for c in v]


def rigid_body(rb):
    return {
        "id": rb.id_num,
        "pos": vec(rb.pos),
        "rot": vec(rb.rot),
        "error": f32(rb.error),
        "tracking_valid": bool(rb.tracking_valid),
    }


def labeled_marker(m):
    return {
        "id": m.id_num,
        "pos": vec(m.pos),
        "size": f32(m.size),
        "params": m.param,
        "residual_mm": f64(m.residual),
    }


def frame(datagram, consumed, mocap):
    suffix = mocap.suffix_data
    assets = mocap.asset_data.asset_list if mocap.asset_data is not None else []
    end = datagram[consumed : consumed + 4]
    return {
        "message_id": int.from_bytes(datagram[0:2], "little"),
        "frame_number": mocap.prefix_data.frame_number,
        "marker_sets": [
            {
                "name": m.model_name.decode("utf-8"),
                "markers": [vec(p) for p in m.marker_pos_list],
            }
            for m in mocap.marker_set_data.marker_data_list
        ],
        "other_markers": [vec(p) for p in mocap.legacy_other_markers.marker_pos_list],
        "rigid_bodies": [rigid_body(rb) for rb in mocap.rigid_body_data.rigid_body_list],
        "skeletons": [
            {"id": s.id_num, "rigid_bodies": [rigid_body(rb) for rb in s.rigid_body_list]}
            for s in mocap.skeleton_data.skeleton_list
        ],
        "assets": [
            {
                "id": a.asset_id,
                "rigid_bodies": [
                    {
                        "id": rb.id_num,
                        "pos": vec(rb.pos),
                        "rot": vec(rb.rot),
                        "error": f32(rb.mean_error),
                        "params": rb.param,
                    }
                    for rb in a.rigid_body_list
                ],
                "markers": [
                    {
                        "id": m.marker_id,
                        "pos": vec(m.pos),
                        "size": f32(m.marker_size),
                        "params": m.marker_params,
                        "residual": f32(m.residual),
                    }
                    for m in a.marker_list
                ],
            }
            for a in assets
        ],
        "labeled_markers": [
            labeled_marker(m) for m in mocap.labeled_marker_data.labeled_marker_list
        ],
        "force_plates": len(mocap.force_plate_data.force_plate_list),
        "devices": len(mocap.device_data.device_list),
        "timecode": suffix.timecode,
        "timecode_sub": suffix.timecode_sub,
        "timestamp": f64(suffix.timestamp),
        "camera_mid_exposure": suffix.stamp_camera_mid_exposure,
        "camera_data_received": suffix.stamp_data_received,
        "transmit": suffix.stamp_transmit,
        # -1 is the depacketizer's "not read" value.
        "precision_secs": suffix.prec_timestamp_secs,
        "precision_frac_secs": suffix.prec_timestamp_frac_secs,
        "params": suffix.param,
        "consumed": consumed,
        "end_of_data": int.from_bytes(end, "little", signed=True) if len(end) == 4 else None,
        "length": len(datagram),
    }


def decode(client, datagram, major, minor):
    packet_size = int.from_bytes(datagram[2:4], byteorder="little", signed=True)
    # Its warnings go to stdout; keep stdout for the JSON.
    with contextlib.redirect_stdout(io.StringIO()):
        consumed, mocap = client._NatNetClient__unpack_mocap_data(
            datagram[4:], packet_size, major, minor
        )
    return frame(datagram, 4 + consumed, mocap)


def main():
    client = NatNetClient()
    for line in sys.stdin:
        if not line.strip():
            continue
        version, hex_bytes = line.split()
        major, minor = (int(p) for p in version.split("."))
        try:
            out = {"frame": decode(client, bytes.fromhex(hex_bytes), major, minor)}
        except Exception as e:  # noqa: BLE001 - the test reports whatever the reader raised
            out = {"error": f"{type(e).__name__}: {e}"}
        print(json.dumps(out), flush=True)


if __name__ == "__main__":
    main()
