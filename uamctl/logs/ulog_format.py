"""ULog message layout constants (PX4 ``docs/en/dev_log/ulog_file_format.md``).

The file is a 16-byte header (7 magic bytes, version, uint64 start timestamp in µs) followed by
messages ``uint16 msg_size, uint8 msg_type, payload[msg_size]``, little endian throughout.
The definitions section (B first, then F/I/M/P/Q) ends at the first A, L or C message.
"""

from __future__ import annotations

import struct

MAGIC = b"ULog\x01\x12\x35"
FILE_VERSION = 1
HEADER_SIZE = 16
MSG_HEADER = struct.Struct("<HB")
MSG_HEADER_SIZE = 3
SYNC_MAGIC = b"\x2f\x73\x13\x20\x25\x0c\xbb\x12"

FLAG_BITS = ord("B")
FORMAT = ord("F")
INFO = ord("I")
INFO_MULTIPLE = ord("M")
PARAMETER = ord("P")
PARAMETER_DEFAULT = ord("Q")
ADD_LOGGED = ord("A")
REMOVE_LOGGED = ord("R")
DATA = ord("D")
LOGGING = ord("L")
LOGGING_TAGGED = ord("C")
SYNC = ord("S")
DROPOUT = ord("O")

MESSAGE_TYPES = frozenset(
    {FLAG_BITS, FORMAT, INFO, INFO_MULTIPLE, PARAMETER, PARAMETER_DEFAULT, ADD_LOGGED,
     REMOVE_LOGGED, DATA, LOGGING, LOGGING_TAGGED, SYNC, DROPOUT}
)
DEFINITION_TYPES = frozenset({FORMAT, INFO, INFO_MULTIPLE, PARAMETER, PARAMETER_DEFAULT})

# incompat_flags[0] bit 0: data appended; the offsets in the B message say where.
INCOMPAT_DATA_APPENDED = 0x01
# compat_flags[0] bit 0: the log contains default-parameter (Q) messages.
COMPAT_DEFAULT_PARAMETERS = 0x01
FLAG_BITS_PAYLOAD_SIZE = 40

# ULog basic types: struct code, size.
BASIC_TYPES: dict[str, tuple[str, int]] = {
    "int8_t": ("b", 1),
    "uint8_t": ("B", 1),
    "int16_t": ("h", 2),
    "uint16_t": ("H", 2),
    "int32_t": ("i", 4),
    "uint32_t": ("I", 4),
    "int64_t": ("q", 8),
    "uint64_t": ("Q", 8),
    "float": ("f", 4),
    "double": ("d", 8),
    "bool": ("?", 1),
    "char": ("c", 1),
}

# PX4 log levels of L/C messages: ASCII digits '0' (emergency) .. '7' (debug), like syslog.
LOG_LEVELS = {
    "EMERGENCY": ord("0"),
    "ALERT": ord("1"),
    "CRITICAL": ord("2"),
    "ERROR": ord("3"),
    "WARNING": ord("4"),
    "NOTICE": ord("5"),
    "INFO": ord("6"),
    "DEBUG": ord("7"),
}
LOG_LEVEL_NAMES = {v: k for k, v in LOG_LEVELS.items()}
