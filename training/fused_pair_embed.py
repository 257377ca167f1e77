"""weaver's ParT pair embedding in training, by one C kernel (training/pair_embed.c).

`use_fused_pair_embed(pair_embed)` makes a weaver `PairEmbed` run its training forward and
backward pass (the pair features, the batch-norm / 1x1-convolution / GELU MLP with batch
statistics over the pairs, the symmetric scatter) in `pair_embed.c`: the same parameters, the
same arithmetic up to float rounding (statistics in double, erf to 1.5e-7), the same running
statistics; eval mode, inference and the ONNX export keep weaver's own code. Why: in
PyTorch each layer of the MLP is a pass of its own over a few hundred thousand pairs x 16
channels, forward and backward, which made the pair embedding about two thirds of a training
step on a CPU (BENCHMARKS.md "Training the toy ParT").

The kernel is compiled on first use with the system's C compiler (`CC`, default `cc`) for this
CPU and cached under ~/.cache/hh4b-training. `training/check_fused_pair_embed.py` compares it
with weaver's code.
"""

import ctypes
import functools
import hashlib
import mmap
import os
import subprocess
import tempfile
from pathlib import Path

import torch
from torch import nn

SOURCE = Path(__file__).with_name("pair_embed.c")
# Linux's transparent huge page (x86-64).
HUGE_PAGE = 2 << 20
# The kernel's bound on channels per layer (MAX_CH in pair_embed.c).
MAX_CHANNELS = 64
FLAGS = ["-O3", "-march=native", "-ffast-math", "-fopenmp-simd", "-fPIC", "-shared"]


def _cpu_flags():
    """The CPU's feature flags: a kernel built with -march=native runs only where they match."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("flags"):
                return line
    except OSError:
        pass
    return os.uname().machine


@functools.cache
def library():
    """The compiled kernel (ctypes), built once per source, compiler flags and CPU."""
    cc = os.environ.get("CC", "cc")
    key = hashlib.sha256(SOURCE.read_bytes() + " ".join([cc, *FLAGS, _cpu_flags()]).encode()).hexdigest()[:16]
    cache = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "hh4b-training"
    path = cache / f"pair_embed-{key}.so"
    if not path.exists():
        cache.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=cache, suffix=".so", delete=False) as tmp:
            pass
        try:
            subprocess.run([cc, *FLAGS, str(SOURCE), "-o", tmp.name, "-lm"], check=True)
            os.replace(tmp.name, path)
        except (OSError, subprocess.CalledProcessError) as e:
            raise RuntimeError(
                f"could not compile {SOURCE.name} with `{cc}` ({e}): training on a CPU needs a C compiler "
                "(set CC), or MassParT(fused_pairs=False) for weaver's slower code"
            ) from e
        finally:
            if os.path.exists(tmp.name):
                os.unlink(tmp.name)
    lib = ctypes.CDLL(str(path))
    p, i32, i64, f32 = ctypes.c_void_p, ctypes.c_int, ctypes.c_int64, ctypes.c_float
    lib.pair_list.argtypes = [p, i32, i32, p]
    lib.pair_list.restype = i64
    lib.pair_rows.argtypes = [i64]
    lib.pair_rows.restype = i64
    lib.pair_embed_forward.argtypes = [p, i32, p, i64, p, i32, p, p, p, p, f32, p, p, p, p, p, p, p]
    lib.pair_embed_forward.restype = i32
    lib.pair_embed_backward.argtypes = [p, i32, p, i64, p, i32, p, p, p, p, p, p, p, p, p, p, p, p, p, p]
    lib.pair_embed_backward.restype = i32
    return lib


def _ptr(t):
    return ctypes.c_void_p(t.data_ptr())


def _ptrs(tensors):
    return (ctypes.c_void_p * len(tensors))(*[t.data_ptr() for t in tensors])


def mlp_layers(embed):
    """(batch norms, convolutions) of a weaver pair MLP: BN, then (Conv, BN, GELU) for every
    layer but the last, then Conv, BN. Anything else is refused (the kernel computes exactly
    that)."""
    mods = list(embed)
    n_linear = (len(mods) + 1) // 3
    kinds = [nn.BatchNorm1d] + [nn.Conv1d, nn.BatchNorm1d, nn.GELU] * (n_linear - 1) + [nn.Conv1d, nn.BatchNorm1d]
    if len(mods) != len(kinds) or not all(isinstance(m, k) for m, k in zip(mods, kinds)):
        raise ValueError(f"not a pair MLP the fused kernel computes: {embed}")
    norms = [m for m in mods if isinstance(m, nn.BatchNorm1d)]
    convs = [m for m in mods if isinstance(m, nn.Conv1d)]
    for m in mods:
        if isinstance(m, nn.GELU) and m.approximate != "none":
            raise ValueError("the fused kernel computes the exact GELU")
        if isinstance(m, nn.Conv1d) and (m.kernel_size != (1,) or m.bias is None or m.out_channels > MAX_CHANNELS):
            raise ValueError(f"the fused kernel needs 1x1 convolutions with a bias, at most {MAX_CHANNELS} channels")
        if isinstance(m, nn.BatchNorm1d) and not (m.affine and m.track_running_stats and m.momentum is not None):
            raise ValueError("the fused kernel needs affine batch norms with running statistics and a momentum")
    if len({m.eps for m in norms}) != 1:
        raise ValueError("the fused kernel needs one eps for all batch norms")
    return norms, convs


def huge_page_floats(count):
    """A float32 tensor of `count` zeros in memory the kernel may back with 2 MB pages (Linux's
    transparent huge pages on request, `madvise`): the passes stream through a few hundred MB,
    and with 4 kB pages each block of each array began with a TLB miss."""
    size = -(-count * 4 // HUGE_PAGE) * HUGE_PAGE
    buffer = mmap.mmap(-1, size, flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS)
    if hasattr(mmap, "MADV_HUGEPAGE"):
        buffer.madvise(mmap.MADV_HUGEPAGE)
    return torch.frombuffer(buffer, dtype=torch.float32, count=count)


class Workspace:
    """The buffers of one forward-backward pair: the pairs, the activations the backward pass
    reads, and its two gradient buffers, carved from one allocation that grows as needed and is
    reused by the next step (fresh pages of a few hundred MB each step cost more than the
    kernel's arithmetic)."""

    POOL = []

    def __init__(self):
        self.ints = torch.empty(0, dtype=torch.int32)
        self.floats = torch.empty(0)

    @classmethod
    def take(cls):
        return cls.POOL.pop() if cls.POOL else cls()

    def give_back(self):
        Workspace.POOL.append(self)

    def pairs(self, count):
        if self.ints.numel() < 3 * count:
            self.ints = torch.empty(3 * count, dtype=torch.int32)
        return self.ints

    def carve(self, sizes):
        """Views of `sizes` floats each, side by side."""
        total = sum(sizes)
        if self.floats.numel() < total:
            self.floats = huge_page_floats(total)
        out, at = [], 0
        for size in sizes:
            out.append(self.floats[at : at + size])
            at += size
        return out


class _FusedPairEmbed(torch.autograd.Function):
    @staticmethod
    def forward(ctx, vectors, mask, norms, convs, *params):
        lib = library()
        n_events, n_components, n_particles = vectors.shape
        if n_components != 4:
            raise ValueError(f"the pair embedding needs (px, py, pz, E) per particle, got {n_components} components")
        v = vectors.detach().float().contiguous()
        m = mask.detach().float().reshape(n_events, n_particles).contiguous()
        work = Workspace.take()
        pairs = work.pairs(n_events * n_particles * (n_particles + 1) // 2)
        n_pairs = lib.pair_list(_ptr(m), n_events, n_particles, _ptr(pairs))
        if n_pairs < 2:  # as torch's batch norm in training
            raise ValueError(f"the pair embedding's batch norms need 2 or more particle pairs in a batch, got {n_pairs}")
        dims = [convs[0].in_channels] + [c.out_channels for c in convs]
        hidden = dims[1:-1]  # the widths with a GELU: act[k], slope[k] for k = 1..n_linear-1
        rows = lib.pair_rows(n_pairs)  # whole blocks of pairs
        buffers = work.carve([rows * d for d in dims + hidden + hidden] + [2 * rows * max(dims)])
        z = buffers[: len(dims)]
        act = [z[0]] + buffers[len(dims) : len(dims) + len(hidden)]  # act[0], slope[0]: unused
        slope = [z[0]] + buffers[len(dims) + len(hidden) : -1]
        dims_c = (ctypes.c_int * len(dims))(*dims)
        w = [c.weight.detach()[:, :, 0].contiguous() for c in convs]
        b = [c.bias.detach().contiguous() for c in convs]
        gamma = [n.weight.detach().contiguous() for n in norms]
        beta = [n.bias.detach().contiguous() for n in norms]
        mean, rstd, var = (torch.empty(len(norms), MAX_CHANNELS) for _ in range(3))
        y = torch.zeros(n_events, dims[-1], n_particles, n_particles)
        status = lib.pair_embed_forward(
            _ptr(v), n_particles, _ptr(pairs), n_pairs, dims_c, len(convs), _ptrs(w), _ptrs(b), _ptrs(gamma),
            _ptrs(beta), norms[0].eps, _ptrs(z), _ptrs(act), _ptrs(slope), _ptr(mean), _ptr(rstd), _ptr(var), _ptr(y),
        )
        if status != 0:
            raise MemoryError("the fused pair embedding ran out of memory")
        with torch.no_grad():
            for k, norm in enumerate(norms):
                c = dims[k]
                unbiased = var[k, :c] * (n_pairs / max(n_pairs - 1, 1))
                norm.running_mean.mul_(1 - norm.momentum).add_(norm.momentum * mean[k, :c])
                norm.running_var.mul_(1 - norm.momentum).add_(norm.momentum * unbiased)
                norm.num_batches_tracked += 1
        ctx.state = (work, n_particles, pairs, n_pairs, dims, dims_c, w, gamma, beta, z, act, slope, mean, rstd,
                     buffers[-1])
        return y

    @staticmethod
    def backward(ctx, dy):
        work, n_particles, pairs, n_pairs, dims, dims_c, w, gamma, beta, z, act, slope, mean, rstd, scratch = ctx.state
        del ctx.state
        g, g_next = scratch.chunk(2)
        dw = [torch.empty(dims[k + 1], dims[k]) for k in range(len(w))]
        db = [torch.empty(dims[k + 1]) for k in range(len(w))]
        dgamma = [torch.empty(d) for d in dims]
        dbeta = [torch.empty(d) for d in dims]
        status = library().pair_embed_backward(
            _ptr(dy.float().contiguous()), n_particles, _ptr(pairs), n_pairs, dims_c, len(w), _ptrs(w),
            _ptrs(gamma), _ptrs(beta), _ptrs(z), _ptrs(act), _ptrs(slope), _ptr(mean), _ptr(rstd), _ptr(g),
            _ptr(g_next), _ptrs(dw), _ptrs(db), _ptrs(dgamma), _ptrs(dbeta),
        )
        work.give_back()
        if status != 0:
            raise MemoryError("the fused pair embedding ran out of memory")
        grads = [dgamma[0], dbeta[0]]
        for k in range(len(w)):
            grads += [dw[k][:, :, None], db[k], dgamma[k + 1], dbeta[k + 1]]
        return (None, None, None, None, *grads)


def _params(norms, convs):
    """The parameters in _FusedPairEmbed's order: BN0, then per layer conv weight, conv bias, BN."""
    out = [norms[0].weight, norms[0].bias]
    for conv, norm in zip(convs, norms[1:]):
        out += [conv.weight, conv.bias, norm.weight, norm.bias]
    return out


def use_fused_pair_embed(pair_embed):
    """Routes a weaver `PairEmbed`'s training passes on the CPU through the kernel (compiled at
    the first); eval mode and other devices keep weaver's code. Refuses pair embeddings the
    kernel does not compute (ValueError)."""
    if not (
        pair_embed.is_symmetric
        and not pair_embed.remove_self_pair
        and pair_embed.pairwise_lv_dim == 4
        and pair_embed.pairwise_input_dim == 0
        and getattr(pair_embed.pairwise_lv_fts, "func", None).__name__ == "pairwise_lv_fts_pp"
    ):
        raise ValueError("the fused kernel computes the four symmetric 'pp' pair features with self pairs only")
    norms, convs = mlp_layers(pair_embed.embed)
    weaver_forward = pair_embed.forward

    def forward(x, uu=None, mask=None):
        if not pair_embed.training or mask is None or uu is not None or x.device.type != "cpu":
            return weaver_forward(x, uu=uu, mask=mask)
        return _FusedPairEmbed.apply(x, mask, norms, convs, *_params(norms, convs))

    pair_embed.forward = forward
