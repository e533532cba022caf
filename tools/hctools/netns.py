"""netns: private Linux network namespaces for runs (make soak) and the two-host test.

    ns = Namespace.create('hc-soak')          # lo up, multicast group routed via lo
    subprocess.run(ns.exec_argv(['tools/run', ...]))
    ns.delete()

    pair = VethPair.create('hc-2h')           # two namespaces joined by a veth pair
    ... pair.a, pair.b (Namespace); pair.delete()

Why namespaces. A run in its own namespace has its own /proc/net/snmp (make soak's UDP
receive-buffer error counts are then this run's alone, not the whole host's) and its own
ports. Two namespaces joined by a veth pair are two hosts on one cable: packets between
them really cross an interface, as they would between two machines.

Nothing leaves the pair. A namespace starts with nothing but a down `lo`; VethPair adds only
the two ends of its own veth pair (one in each namespace), addresses from a private /30
(10.76.67.1 and .2) that exist inside the namespaces only, no default route and no other
route than the /30 itself and the LCM multicast group 239.255.76.67/32 via the veth. The
host's interfaces, routes and addresses are untouched; a packet in either namespace can only
go to the other one. `assert_isolated` checks this (interfaces and routes) before a run.

Names are unique per process and call (prefix, pid, random suffix), so parallel runs never
clash; interface names stay within Linux's 15 characters. Everything created is deleted by
delete() (also after a failure: use try/finally or addCleanup), and deleting a namespace
deletes the veth end inside it (and with it the peer). A process killed before its cleanup
leaves its namespaces behind: the next create() with the same prefix deletes those whose
process is gone.
Needs root (CAP_SYS_ADMIN) and `ip` (Debian package iproute2); unavailable() says why not.
"""
import os
import shutil
import subprocess
import uuid

GROUP = '239.255.76.67'
PAIR_NET = ('10.76.67.1', '10.76.67.2', 30)


class NetnsError(RuntimeError):
    pass


def _run(argv):
    p = subprocess.run(argv, capture_output=True, text=True)
    if p.returncode != 0:
        raise NetnsError(f"`{' '.join(argv)}` failed (exit {p.returncode}): "
                         f"{(p.stderr or p.stdout).strip()}")
    return p.stdout


def _ip(*args, ns=None):
    return _run(['ip'] + (['-n', ns] if ns else []) + list(args))


def unique(prefix):
    """prefix-PID-XXXX: unique per process and call."""
    return f'{prefix}-{os.getpid()}-{uuid.uuid4().hex[:4]}'


def unavailable():
    """None when namespaces can be made here, else the reason (for a skip or a fallback)."""
    if shutil.which('ip') is None:
        return "no 'ip' command (Debian package iproute2)"
    if os.geteuid() != 0:
        return 'not root: `ip netns add` needs CAP_SYS_ADMIN'
    name = unique('hc-probe')
    p = subprocess.run(['ip', 'netns', 'add', name], capture_output=True, text=True)
    if p.returncode != 0:
        return f'`ip netns add` failed: {p.stderr.strip()}'
    subprocess.run(['ip', 'netns', 'del', name], capture_output=True)
    return None


def in_private_netns():
    """True when this process runs in a namespace made by `ip netns add` (its network
    namespace is one of /run/netns/*, as `ip netns identify` finds it) that has no default
    route, IPv4 or IPv6 (/proc/net/route, /proc/net/ipv6_route): a namespace from which a
    packet cannot leave for a gateway."""
    try:
        me = os.stat('/proc/self/ns/net').st_ino
        named = {os.stat(os.path.join('/run/netns', f)).st_ino for f in os.listdir('/run/netns')}
    except OSError:
        return False
    if me not in named:
        return False
    try:
        with open('/proc/net/route') as fh:
            if any(ln.split()[1] == '00000000' and ln.split()[7] == '00000000'
                   for ln in list(fh)[1:] if len(ln.split()) > 7):
                return False
        with open('/proc/net/ipv6_route') as fh:
            if any(ln.split()[0] == '0' * 32 and ln.split()[1] == '00' and ln.split()[-1] != 'lo'
                   and ln.split()[4] != '0' * 32 for ln in fh):
                return False
    except OSError:
        pass
    return True


def reap_stale(prefix):
    """Deletes namespaces named prefix-PID-XXXX whose PID is gone (a run killed before its
    cleanup); returns their names."""
    try:
        names = [ln.split()[0] for ln in _run(['ip', 'netns', 'list']).splitlines() if ln.strip()]
    except NetnsError:
        return []
    gone = []
    for n in names:
        parts = n.rsplit('-', 2)
        if len(parts) == 3 and parts[0] == prefix and parts[1].isdigit() and \
                not os.path.exists(f'/proc/{parts[1]}'):
            subprocess.run(['ip', 'netns', 'del', n], capture_output=True)
            gone.append(n)
    return gone


class Namespace:
    def __init__(self, name):
        self.name = name
        self.alive = True

    @classmethod
    def create(cls, prefix, route_group_via_lo=True):
        """A new namespace with `lo` up; with route_group_via_lo the LCM multicast group is
        routed via lo (one host inside the namespace, as tools/lo-route does on the host)."""
        reap_stale(prefix)
        name = unique(prefix)
        _run(['ip', 'netns', 'add', name])
        ns = cls(name)
        try:
            _ip('link', 'set', 'lo', 'up', ns=name)
            if route_group_via_lo:
                _ip('link', 'set', 'lo', 'multicast', 'on', ns=name)
                _ip('route', 'add', f'{GROUP}/32', 'dev', 'lo', ns=name)
        except NetnsError:
            ns.delete()
            raise
        return ns

    def exec_argv(self, argv):
        return [shutil.which('ip') or 'ip', 'netns', 'exec', self.name] + list(argv)

    def read(self, path):
        """A file as seen from inside the namespace (e.g. /proc/net/snmp)."""
        return _run(self.exec_argv(['cat', path]))

    def links(self):
        """Interface names in the namespace."""
        out = _ip('-o', 'link', 'show', ns=self.name)
        return [ln.split(':')[1].strip().split('@')[0] for ln in out.splitlines() if ':' in ln]

    def routes(self, family=4):
        """The main table's routes (`ip route show`)."""
        return [ln.strip() for ln in _ip(f'-{family}', 'route', 'show', ns=self.name).splitlines()
                if ln.strip()]

    def delete(self):
        if self.alive:
            subprocess.run(['ip', 'netns', 'del', self.name], capture_output=True)
            self.alive = False


class VethPair:
    """Two namespaces a and b joined by one veth pair: a has 10.76.67.1/30 on its end, b
    10.76.67.2/30; in each the LCM group is routed via the veth end (not lo)."""

    def __init__(self, a, b, if_a, if_b):
        self.a, self.b, self.if_a, self.if_b = a, b, if_a, if_b

    @classmethod
    def create(cls, prefix):
        a = Namespace.create(prefix + 'a', route_group_via_lo=False)
        try:
            b = Namespace.create(prefix + 'b', route_group_via_lo=False)
        except NetnsError:
            a.delete()
            raise
        tag = uuid.uuid4().hex[:8]
        if_a, if_b = f'hcv{tag}a', f'hcv{tag}b'
        pair = cls(a, b, if_a, if_b)
        try:
            _run(['ip', 'link', 'add', if_a, 'netns', a.name, 'type', 'veth',
                  'peer', 'name', if_b, 'netns', b.name])
            addr_a, addr_b, bits = PAIR_NET
            for ns, ifn, addr in ((a, if_a, addr_a), (b, if_b, addr_b)):
                _ip('addr', 'add', f'{addr}/{bits}', 'dev', ifn, ns=ns.name)
                _ip('link', 'set', ifn, 'multicast', 'on', 'up', ns=ns.name)
                _ip('route', 'add', f'{GROUP}/32', 'dev', ifn, ns=ns.name)
        except NetnsError:
            pair.delete()
            raise
        return pair

    def assert_isolated(self):
        """Raises NetnsError unless each namespace holds only lo and its veth end, its IPv4
        routes are the /30 and the multicast group only, and neither IPv4 nor IPv6 has a
        default route (IPv6 link-local addresses reach only the peer)."""
        net = '%s.0/%d' % (PAIR_NET[0].rsplit('.', 1)[0], PAIR_NET[2])
        for ns, ifn in ((self.a, self.if_a), (self.b, self.if_b)):
            links = sorted(ns.links())
            if links != sorted(['lo', ifn]):
                raise NetnsError(f'namespace {ns.name} has interfaces {links}, expected lo, {ifn}')
            for r in ns.routes(4):
                if r.split()[0] not in (net, GROUP):
                    raise NetnsError(f'namespace {ns.name} has a route out of the pair: {r}')
            for fam in (4, 6):
                d = _ip(f'-{fam}', 'route', 'show', 'default', ns=ns.name).strip()
                if d:
                    raise NetnsError(f'namespace {ns.name} has a default route: {d}')

    def delete(self):
        for ns in (self.a, self.b):
            ns.delete()


def udp_counters(text):
    """{'InErrors': n, 'RcvbufErrors': n, ...}: the Udp: rows of a /proc/net/snmp text."""
    rows = [ln.split() for ln in text.splitlines() if ln.startswith('Udp:')]
    if len(rows) < 2:
        return {}
    return {k: int(v) for k, v in zip(rows[0][1:], rows[1][1:])}
