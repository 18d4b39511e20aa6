"""Prints this client's view of the wire contract, one fact per line, for the Rust drift test
(``tests/harness/tests/python_client.rs`` compares every line with the Rust types)::

    python -m bilbo_client.layout

Lines (tab-separated):

- ``wire_version  N``
- ``type  <Name>  <type name>  <size>  <alignment>``
- ``field  <Name>  <field>  <offset>  <size>`` (every field, in order)
- ``code  <Rust enum>  <name>  <code>``
- ``flag  <Rust flag set>  <name>  <bit>``
- ``service  <what>  <name under the default prefix>``
- ``capacity  <Name>  <bytes>``
- ``range  <metric>  <min>  <max>``
"""

import ctypes
import sys

from . import codes, names, validate, wire


def lines():
    """Every line, in a stable order."""
    out = ["wire_version\t{}".format(wire.WIRE_VERSION)]
    for t in wire.ALL_TYPES:
        out.append(
            "type\t{}\t{}\t{}\t{}".format(
                t.__name__, t.type_name(), ctypes.sizeof(t), ctypes.alignment(t)
            )
        )
        for f, _ in t._fields_:
            d = getattr(t, f)
            out.append("field\t{}\t{}\t{}\t{}".format(t.__name__, f, d.offset, d.size))
    for table in codes.ALL_CODES:
        for name, code in table.entries:
            out.append("code\t{}\t{}\t{}".format(table.rust_name, name, code))
    for table in codes.ALL_FLAGS:
        for name, bit in table.entries:
            out.append("flag\t{}\t{}\t{}".format(table.rust_name, name, bit))
    for what, name in names.ServiceNames(names.DEFAULT_PREFIX).all():
        out.append("service\t{}\t{}".format(what, name))
    out.append("capacity\tName\t{}".format(wire.NAME_CAPACITY))
    out.append("capacity\tText\t{}".format(wire.TEXT_CAPACITY))
    for metric in wire.METRIC_FIELDS:
        lo, hi = validate.METRIC_RANGES[metric]
        out.append("range\t{}\t{!r}\t{!r}".format(metric, lo, hi))
    return out


if __name__ == "__main__":
    sys.stdout.write("\n".join(lines()) + "\n")
