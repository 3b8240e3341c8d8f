"""The sandbox's seccomp filter: the system calls a student script has no business making.

A classic-BPF program for ``SECCOMP_MODE_FILTER`` (x86-64 only; elsewhere :func:`program`
returns None and the run says so): other architectures' calls and the x32 ABI kill the
process; the calls in :data:`DENIED` fail with EPERM; everything else is allowed. Under
bubblewrap it is installed by ``bwrap --seccomp FD`` just before the interpreter starts; where
namespaces are forbidden the sandbox's bootstrap installs it (``prctl``) before the first line
of the script, and it is then what keeps the script off the network: ``socket()`` is denied for
every family (``socketpair()`` stays, it reaches nobody).
"""

from __future__ import annotations

import errno
import platform
import struct

#: x86-64 numbers of the denied calls.
DENIED: dict[str, int] = {
    "socket": 41, "ptrace": 101, "mount": 165, "umount2": 166, "pivot_root": 155,
    "add_key": 248, "request_key": 249, "keyctl": 250, "unshare": 272, "perf_event_open": 298,
    "name_to_handle_at": 303, "open_by_handle_at": 304, "setns": 308,
    "process_vm_readv": 310, "process_vm_writev": 311, "bpf": 321, "userfaultfd": 323,
    "io_uring_setup": 425, "io_uring_enter": 426, "io_uring_register": 427,
}

_AUDIT_ARCH_X86_64 = 0xC000003E
_X32_SYSCALL_BIT = 0x40000000
_LD_W_ABS, _JEQ_K, _JGE_K, _RET_K = 0x20, 0x15, 0x35, 0x06
_RET_ALLOW, _RET_KILL_PROCESS = 0x7FFF0000, 0x80000000
_RET_EPERM = 0x00050000 | errno.EPERM
_ARCH_OFFSET, _NR_OFFSET = 4, 0  # in struct seccomp_data


def _insn(code: int, k: int, jt: int = 0, jf: int = 0) -> bytes:
    return struct.pack("=HBBI", code, jt, jf, k)


def program() -> bytes | None:
    """The filter as ``struct sock_filter`` records (8 bytes each), or None off x86-64."""
    if platform.machine() != "x86_64":
        return None
    denied = sorted(DENIED.values())
    n = len(denied)
    head = [
        _insn(_LD_W_ABS, _ARCH_OFFSET),
        _insn(_JEQ_K, _AUDIT_ARCH_X86_64, jt=1),
        _insn(_RET_K, _RET_KILL_PROCESS),
        _insn(_LD_W_ABS, _NR_OFFSET),
        _insn(_JGE_K, _X32_SYSCALL_BIT, jf=1),
        _insn(_RET_K, _RET_KILL_PROCESS),
    ]
    # jeq i jumps over the remaining (n - 1 - i) tests and the ALLOW to the EPERM return
    tests = [_insn(_JEQ_K, nr, jt=n - i) for i, nr in enumerate(denied)]
    tail = [_insn(_RET_K, _RET_ALLOW), _insn(_RET_K, _RET_EPERM)]
    return b"".join(head + tests + tail)
