"""Signed control messages (docs/signing.md), the Python side of firmware/hal/hal_sign.h.

A signed type (hc.sim_control_t, hc.wrist_config_t, hc.operator_stop_t) ends in an
hc.signature_t, so its payload ends in the 25-byte trailer key_id | counter | mac.
mac = HMAC-SHA256(key, channel + b'\\0' + payload[:-16])[:16] (stdlib hmac, hashlib).

The key: 32 random bytes in a file of mode 0600 (0400 also allowed). Its path: an explicit
one, else $HC_BUS_KEY, else $XDG_CONFIG_HOME/harmonic-compliance/bus.key, else
~/.config/harmonic-compliance/bus.key; generated there (os.urandom) on first use.
"""
import hashlib
import hmac
import os
import stat
import time

KEY_LEN = 32
MAC_LEN = 16
TRAILER_LEN = 25           # key_id 1 + counter 8 + mac 16
EPOCH_S = 1420070400       # 2015-01-01 00:00 UTC: MAVLink 2's timestamp epoch
WINDOW = 6000000           # counter units (10 us): 60 s
ENV = 'HC_BUS_KEY'
SUBPATH = os.path.join('harmonic-compliance', 'bus.key')
REASONS = ('unsigned', 'key_id', 'mac', 'replay', 'stale')
SIGNED_CHANNELS = ('SIM_CONTROL', 'WRIST_CONFIG', 'OPERATOR_STOP')


class BusKeyError(Exception):
    """A key file that cannot be used: the message names the file and what is wrong."""


def key_path(arg=None):
    if arg:
        return arg
    if os.environ.get(ENV):
        return os.environ[ENV]
    xdg = os.environ.get('XDG_CONFIG_HOME')
    if xdg and xdg.startswith('/'):
        return os.path.join(xdg, SUBPATH)
    home = os.environ.get('HOME') or os.path.expanduser('~')
    if not home or not home.startswith('/'):
        raise BusKeyError(f'no bus key path: give --bus-key PATH or set {ENV}, XDG_CONFIG_HOME '
                          f'or HOME')
    return os.path.join(home, '.config', SUBPATH)


def key_id(key):
    """1..255: the first byte of SHA-256(key), 1 if that is 0 (as hal_sign_key_set)."""
    b = hashlib.sha256(key).digest()[0]
    return b if b else 1


class BusKey:
    def __init__(self, key, path=None, created=False):
        if len(key) != KEY_LEN:
            raise BusKeyError(f'a bus key is {KEY_LEN} bytes, not {len(key)}')
        self.key, self.path, self.created = bytes(key), path, created
        self.id = key_id(self.key)


def create_key(path):
    """Generates path (32 bytes of os.urandom, mode 0600, parents 0700) unless it exists;
    safe against a concurrent creator (temporary file linked into place)."""
    os.makedirs(os.path.dirname(os.path.abspath(path)), mode=0o700, exist_ok=True)
    tmp = f'{path}.tmp.{os.getpid()}'
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    try:
        os.write(fd, os.urandom(KEY_LEN))
        os.fsync(fd)
    finally:
        os.close(fd)
    try:
        os.link(tmp, path)
        return True
    except FileExistsError:
        return False
    finally:
        os.unlink(tmp)


def load_key(path=None, create=True):
    """The BusKey at key_path(path); generated first if missing and create. BusKeyError on a
    file that is not regular, has group/other permission bits, is not 32 bytes or unreadable."""
    path = key_path(path)
    created = False
    try:
        os.lstat(path)
    except FileNotFoundError:
        if not create:
            raise BusKeyError(f'bus key {path}: no such file (tools/run generates one on first '
                              f'use)') from None
        created = create_key(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW)
    except OSError as e:
        raise BusKeyError(f'bus key {path}: cannot open it: {e.strerror}') from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise BusKeyError(f'bus key {path}: not a regular file; expected a file of '
                              f'{KEY_LEN} bytes, mode 0600')
        if st.st_mode & 0o077:
            raise BusKeyError(f'bus key {path}: mode {stat.S_IMODE(st.st_mode):04o} lets others '
                              f'read or change it; allowed 0600 or 0400 (chmod 600 {path})')
        if st.st_size != KEY_LEN:
            raise BusKeyError(f'bus key {path}: {st.st_size} bytes; expected exactly {KEY_LEN} '
                              f'(32 random bytes; remove it and tools/run generates a new one)')
        key = os.read(fd, KEY_LEN)
    finally:
        os.close(fd)
    if len(key) != KEY_LEN:
        raise BusKeyError(f'bus key {path}: cannot read {KEY_LEN} bytes: short read')
    return BusKey(key, path, created)


def now_counter():
    """Now in counter units: 10 us since EPOCH_S (wall clock)."""
    return (time.time_ns() // 10000) - EPOCH_S * 100000


def mac(key, channel, covered):
    if isinstance(key, BusKey):
        key = key.key
    return hmac.new(key, channel.encode() + b'\0' + bytes(covered), hashlib.sha256).digest()[:MAC_LEN]


def seal(key, channel, payload, counter, key_id_byte=None):
    """payload (an encoded signed type, trailer contents ignored) with key id, counter and mac
    written into its last 25 bytes."""
    if len(payload) < 8 + TRAILER_LEN:
        raise ValueError(f'a signed payload has at least {8 + TRAILER_LEN} bytes, not {len(payload)}')
    kid = key.id if key_id_byte is None else key_id_byte
    body = bytes(payload[:-TRAILER_LEN]) + bytes([kid]) + int(counter).to_bytes(8, 'big', signed=True)
    return body + mac(key, channel, body)


class Signer:
    """Signs messages for one key with a strictly increasing counter: max(now, last + 1)."""

    def __init__(self, key):
        self.key = key
        self.last = 0

    def next_counter(self):
        c = max(now_counter(), self.last + 1)
        self.last = c
        return c

    def encode(self, channel, msg):
        """msg (an lcm-gen'd signed type) encoded and signed for channel."""
        return seal(self.key, channel, msg.encode(), self.next_counter())


def verify(key, channel, payload):
    """True if payload's mac is key's for channel (no counter rules: tools/spy-style checks)."""
    if len(payload) < 8 + TRAILER_LEN:
        return False
    return hmac.compare_digest(mac(key, channel, payload[:-MAC_LEN]), bytes(payload[-MAC_LEN:]))
