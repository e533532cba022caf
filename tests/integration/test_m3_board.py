"""The Cortex-M3 board in QEMU (docs/m3_target.md): build/m3img/board_echo.elf on Debian's
qemu-system-arm 7.2, machine netduino2, its USART1 on a Unix socket, with the instruction-count
plugin build/m3img/tickcount.so on the markers pil_tick_begin / pil_tick_end.

Checked: the banner; 4 KiB echoed intact; 16 KiB each way intact (and the three rates printed);
the plugin's count of the known interval (2 K + 2 instructions for K loop iterations, interrupts
masked) exact for K = 1, 1000, 100000, without -icount and with -icount shift=3; 200 SysTick
ticks served one by one by board_tick_due; board_ms against the host clock (no -icount: the
virtual clock is the host's, so at most 1000 ms a second, fewer on a loaded host); with -icount shift=3 a SysTick period
holds 125,000 instructions (8 ns each). qemu-system-arm missing is a failure
(make deps installs it), never a skip. QEMU is killed in a finally."""
import os
import shutil
import struct
import subprocess
import tempfile
import time
import unittest

import itutil

ROOT = itutil.ROOT
ELF = os.path.join(ROOT, 'build', 'm3img', 'board_echo.elf')
PLUGIN = os.path.join(ROOT, 'build', 'm3img', 'tickcount.so')
QEMU = 'qemu-system-arm'


def build_image():
    p = subprocess.run(['make', '-s', 'm3-image'], cwd=ROOT, capture_output=True, text=True,
                       timeout=600)
    if p.returncode != 0:
        raise AssertionError(f'make m3-image failed:\n{p.stdout[-3000:]}\n{p.stderr[-3000:]}')


def marker_addresses(elf):
    """{'pil_tick_begin': addr, 'pil_tick_end': addr} from arm-none-eabi-nm (Thumb bit clear)."""
    out = subprocess.run(['arm-none-eabi-nm', elf], capture_output=True, text=True,
                         check=True).stdout
    addr = {}
    for line in out.splitlines():
        f = line.split()
        if len(f) == 3 and f[2] in ('pil_tick_begin', 'pil_tick_end'):
            addr[f[2]] = int(f[0], 16) & ~1
    assert set(addr) == {'pil_tick_begin', 'pil_tick_end'}, f'markers not in {elf}: {addr}'
    return addr


class Board:
    """qemu-system-arm -M netduino2 with USART1 on a Unix socket server (wait=on: the guest
    starts when we connect) and the tickcount plugin; the host side is the socket client."""

    def __init__(self, tmp, icount=None):
        self.tmp = tmp
        self.sock_path = os.path.join(tmp, 'link.sock')
        self.counts_path = os.path.join(tmp, 'ticks.txt')
        self.log_path = os.path.join(tmp, 'qemu.log')
        a = marker_addresses(ELF)
        self.argv = [QEMU, '-M', 'netduino2', '-nographic', '-kernel', ELF,
                     '-chardev', f'socket,id=link,path={self.sock_path},server=on,wait=on',
                     '-serial', 'chardev:link', '-monitor', 'none',
                     '-plugin', f'{PLUGIN},begin={a["pil_tick_begin"]:#x},'
                                f'end={a["pil_tick_end"]:#x},out={self.counts_path},flush=1',
                     '-d', 'plugin', '-D', self.log_path]
        if icount:
            self.argv += ['-icount', icount]
        self.proc = None
        self.sock = None

    def start(self):
        import socket
        self.proc = subprocess.Popen(self.argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT)
        deadline = time.monotonic() + 10
        while True:
            if self.proc.poll() is not None:
                raise AssertionError(f'qemu exited {self.proc.returncode}: '
                                     f'{self.proc.stdout.read().decode(errors="replace")}\n'
                                     f'{" ".join(self.argv)}')
            try:
                s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
                s.connect(self.sock_path)
                break
            except OSError:
                s.close()
                if time.monotonic() > deadline:
                    raise AssertionError('qemu did not open the link socket in 10 s')
                time.sleep(0.02)
        s.settimeout(20)
        self.sock = s
        banner = self.read(9)
        assert banner == b'PIL-ECHO\n', f'banner {banner!r}'

    def read(self, n):
        b = bytearray()
        while len(b) < n:
            c = self.sock.recv(n - len(b))
            if not c:
                raise AssertionError(f'link closed after {len(b)} of {n} bytes')
            b += c
        return bytes(b)

    def send(self, b):
        self.sock.sendall(b)

    def cmd(self, code, arg):
        self.send(bytes([code]) + struct.pack('<I', arg))

    def time(self):
        self.send(b'\x80')
        code, ms, missed = struct.unpack('<BII', self.read(9))
        assert code == 0x80
        return ms, missed

    def counts(self):
        with open(self.counts_path) as fh:
            return [tuple(int(x) for x in line.split()) for line in fh if line.strip()]

    def stop(self):
        if self.sock is not None:
            self.sock.close()
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
        if self.proc is not None:
            self.proc.wait(timeout=10)
            self.proc.stdout.close()


class M3BoardTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        if shutil.which(QEMU) is None:
            raise AssertionError(f'{QEMU} not found: run make deps (tools/deps installs '
                                 f"Debian's qemu-system-arm)")
        build_image()

    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix='m3board-')

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def test_link_echo_and_throughput(self):
        b = Board(self.tmp)
        try:
            b.start()
            n = 16384
            data = bytes((i * 37 + (i >> 7)) & 0x7f for i in range(n))
            t = time.monotonic()
            b.send(data[:4096])
            back = b.read(4096)
            echo = 4096 / (time.monotonic() - t)
            self.assertEqual(back, data[:4096], 'echo not intact')
            t = time.monotonic()
            b.cmd(0x82, n)
            got = b.read(n + 1)
            down = n / (time.monotonic() - t)
            self.assertEqual(got, bytes(i & 0x7f for i in range(n)) + b'\x82')
            t = time.monotonic()
            b.cmd(0x83, n)
            b.send(data)
            code, s = struct.unpack('<BI', b.read(5))
            up = n / (time.monotonic() - t)
            self.assertEqual((code, s), (0x83, sum(data) & 0xffffffff))
            print(f'\nm3 link (QEMU 7.2 netduino2 USART1 <-> Unix socket, no -icount): '
                  f'host->board {up:.0f} B/s, board->host {down:.0f} B/s, '
                  f'echo {echo:.0f} B/s (4096 B round trip)')
        finally:
            b.stop()

    def known_intervals(self, icount):
        b = Board(self.tmp, icount)
        ks = (1, 1000, 100000)
        try:
            b.start()
            for k in ks:
                b.cmd(0x81, k)
                self.assertEqual(b.read(5), b'\x81' + struct.pack('<I', k))
            c = b.counts()
        finally:
            b.stop()
        self.assertEqual(c, [(i, 2 * k + 2) for i, k in enumerate(ks)],
                         f'tickcount plugin (icount {icount}): counts {c}')
        return c

    def test_plugin_counts_the_known_interval_exactly(self):
        c = self.known_intervals(None)
        print(f'\ntickcount: known interval K = 1, 1000, 100000 -> {[x[1] for x in c]} '
              f'instructions (2 K + 2), no -icount')

    def test_plugin_counts_the_known_interval_exactly_with_icount(self):
        c = self.known_intervals('shift=3')
        print(f'\ntickcount: known interval K = 1, 1000, 100000 -> {[x[1] for x in c]} '
              f'instructions (2 K + 2), -icount shift=3')

    def test_systick_rate_and_tick_due(self):
        b = Board(self.tmp)
        try:
            b.start()
            ms0, _ = b.time()
            t0 = time.monotonic()
            time.sleep(1.0)
            ms1, _ = b.time()
            host_ms = (time.monotonic() - t0) * 1000
            b.cmd(0x84, 200)
            code, ms2, missed = struct.unpack('<BII', b.read(9))
            self.assertEqual(code, 0x84)
            c = b.counts()
        finally:
            b.stop()
        rate = (ms1 - ms0) / host_ms
        print(f'\nSysTick: board_ms advanced {ms1 - ms0} ms in {host_ms:.0f} ms of host time '
              f'(x{rate:.3f}); 200 ticks by board_tick_due: {missed} missed, '
              f'plugin intervals {len(c)}, instructions per empty tick {sorted(set(x[1] for x in c))}')
        # no -icount: virtual time is host time; SysTick interrupts that QEMU delivers late
        # coalesce (one pending bit), so a loaded host loses some, as many as the load takes
        # (0.46 of 1 kHz seen beside a busy loop on both cores): how many is a figure of the
        # machine, printed above, not a verdict. What holds on any load: SysTick runs, and
        # never faster than 1 kHz of host time (5 % for the reads' own latency). The 1 ms
        # period itself is checked exactly, in instructions, by the -icount test below.
        self.assertGreater(ms1 - ms0, 0, 'SysTick does not run')
        self.assertLess(rate, 1.05, 'SysTick faster than 1 kHz of host time')
        self.assertEqual(len(c), 200, 'one plugin interval per served tick')
        self.assertEqual(len(set(x[1] for x in c)), 1, 'an empty tick has one instruction count')

    def test_systick_period_in_instructions_with_icount(self):
        """-icount shift=3: virtual time is 8 ns per instruction, so a 1 ms SysTick period holds
        125,000 instructions (the plugin counts them: one interval per period, including the
        SysTick handler; the polling loop's granularity makes it a few tens more or less)."""
        b = Board(self.tmp, 'shift=3')
        try:
            b.start()
            b.cmd(0x85, 20)
            code, _, _ = struct.unpack('<BII', b.read(9))
            self.assertEqual(code, 0x85)
            c = [x[1] for x in b.counts()]
        finally:
            b.stop()
        print(f'\n-icount shift=3: instructions per SysTick period (20 periods): min {min(c)} '
              f'max {max(c)} (1 ms / 8 ns = 125000)')
        self.assertEqual(len(c), 20)
        for n in c:
            self.assertLess(abs(n - 125000), 200, f'period of {n} instructions, not ~125000')


if __name__ == '__main__':
    unittest.main()
