"""mjil's embedded Python helper (bindings/src/python.rs runs it): the restricted unpickler
for CS285's files with its checked stand-ins and limits, numpy file I/O that checks before it
reads, and version queries. Only plain nodes leave it; scripts/fuzz_loaders.py fuzzes it.
"""
import io, os, pickle, pickletools, stat, sys, zipfile
import numpy as np

# Limits on what one input file may produce (docs: README "Limits on input files"). Counts
# include every reference: a shared object is converted once, but each use of it downstream
# is a copy, so a file of 3000 references to one path is as big as 3000 paths.
MAX_FILE_BYTES = None           # bytes on disk: set_limits, from bindings' MAX_INPUT_BYTES
MAX_ELEMENTS = None             # array elements in all (MAX_FILE_BYTES as float64)
MAX_NODES = 1 << 20             # lists, dicts and scalars in all
MAX_DEPTH = 64                  # nesting of lists and dicts
MAX_NPZ_MEMBERS = 100_000
MAX_EXPANSION = 16              # what a pickle may produce, as a multiple of its own size
MAX_NPZ_EXPANSION = 256         # what an .npz may inflate to, as a multiple of its size
MAX_OPCODES = 1 << 21           # a pickle's opcodes (the course's files hold a few hundred)

def set_limits(max_file_bytes):
    """The file limit mjil holds every input to (python.rs calls this as it loads the module)."""
    global MAX_FILE_BYTES, MAX_ELEMENTS
    MAX_FILE_BYTES, MAX_ELEMENTS = max_file_bytes, max_file_bytes // 8

class Refused(Exception):
    pass

class RefusedGlobal(Exception):
    pass

# Stands for numpy.ndarray, which pickles name only as the first argument of _reconstruct:
# calling ndarray itself would build arrays of any shape and stride over any buffer.
class _NdarrayToken:
    __slots__ = ()
    def __repr__(self):
        return "numpy.ndarray"
NDARRAY = _NdarrayToken()

SIMPLE_DTYPES = {"b1", "?", "bool", "f2", "f4", "f8", "float16", "float32", "float64",
                 "i1", "i2", "i4", "i8", "int8", "int16", "int32", "int64",
                 "u1", "u2", "u4", "u8", "uint8", "uint16", "uint32", "uint64"}

def simple_dtype(d):
    return d.kind in "biuf" and d.fields is None and d.subdtype is None and d.itemsize in (1, 2, 4, 8)

# numpy's own __setstate__ of dtypes and arrays is never called with a file's state (a
# 97-byte pickle found by scripts/fuzz_loaders.py crashes numpy's dtype.__setstate__): the
# stand-ins below take BUILD's state themselves, check it against the exact form numpy
# writes, and build arrays with np.frombuffer from the file's bytes.
class DtypeSpec:
    """numpy.dtype(name, align, copy) as a pickle builds it; BUILD may only set byte order."""
    __slots__ = ("dtype",)

    def __init__(self, name):
        self.dtype = np.dtype(name)

    def __setstate__(self, state):
        if (not isinstance(state, tuple) or len(state) != 8 or state[0] != 3
                or state[1] not in ("<", ">", "|", "=") or state[2:] != (None, None, None, -1, -1, 0)):
            raise Refused(f"dtype state {state!r} refused: not numpy's form for a plain dtype")
        if state[1] != "|":
            self.dtype = self.dtype.newbyteorder(state[1])

class ArraySpec:
    """_reconstruct(ndarray, (0,), b'b') as a pickle builds it; BUILD gives its contents."""
    __slots__ = ("array",)

    def __init__(self):
        self.array = None

    def __setstate__(self, state):
        if not isinstance(state, tuple) or len(state) != 5 or state[0] != 1:
            raise Refused(f"array state of type {type(state).__name__} refused: not numpy's form")
        _, shape, dtype, fortran, raw = state
        if not isinstance(dtype, DtypeSpec):
            raise Refused(f"array state: dtype {dtype!r} refused")
        if not isinstance(fortran, bool):
            raise Refused(f"array state: is_fortran {fortran!r} refused")
        self.array = _frombuffer(raw, dtype, tuple(shape) if isinstance(shape, tuple) else shape,
                                 "F" if fortran else "C")

def _dtype(obj, align=False, copy=False):
    name = obj.lstrip("<>|=") if isinstance(obj, str) else None
    if name not in SIMPLE_DTYPES:
        raise Refused(f"numpy.dtype({obj!r}) refused: only plain numeric dtypes may be loaded")
    return DtypeSpec(obj)

def _checked_dtype(d, what):
    if isinstance(d, DtypeSpec):
        d = d.dtype
    if not isinstance(d, np.dtype) or not simple_dtype(d):
        raise Refused(f"{what}: dtype {d!r} refused: only plain numeric dtypes may be loaded")
    return d

def _reconstruct(cls, shape, typecode):
    # numpy's pickles always call _reconstruct(ndarray, (0,), b'b') and fill the array with
    # BUILD from the file's own bytes; any other shape would allocate from a number.
    if cls is not NDARRAY or tuple(shape) != (0,) or typecode != b"b":
        raise Refused(f"_reconstruct{(cls, shape, typecode)!r} refused: not numpy's own form")
    return ArraySpec()

def _frombuffer(buf, dtype, shape, order):
    if not isinstance(buf, (bytes, bytearray)):
        raise Refused(f"_frombuffer: buffer of type {type(buf).__name__} refused")
    d = _checked_dtype(dtype, "_frombuffer")
    if not isinstance(shape, tuple) or not all(type(n) is int and n >= 0 for n in shape):
        raise Refused(f"_frombuffer: shape {shape!r} refused")
    count = 1
    for n in shape:
        count *= n
    if count * d.itemsize != len(buf):
        raise Refused(f"_frombuffer: shape {shape} of {d} needs {count * d.itemsize} bytes, the file holds {len(buf)}")
    if order not in ("C", "F"):
        raise Refused(f"_frombuffer: order {order!r} refused")
    # A copy of the bytes: the array must not keep a view into the unpickler's buffers.
    return np.frombuffer(bytes(buf), dtype=d).reshape(shape, order=order)

def _encode(obj, encoding="utf-8", errors="strict"):
    # numpy stores raw array bytes as latin-1 text in protocol 2 pickles; nothing else may be
    # encoded (other codecs grow their input, nested they reach gigabytes).
    if not isinstance(obj, str) or encoding not in ("latin1", "latin-1") or errors != "strict":
        raise Refused(f"_codecs.encode of a {type(obj).__name__} as {encoding!r} refused: only numpy's latin-1 array bytes")
    return obj.encode("latin1")

# The only globals CS285's expert files reference (policies: _reconstruct, ndarray, dtype,
# _codecs.encode; data: _frombuffer, dtype), under numpy 1's and numpy 2's module names,
# each replaced by a checked stand-in.
ALLOWED = {
    ("numpy.core.multiarray", "_reconstruct"): _reconstruct,
    ("numpy._core.multiarray", "_reconstruct"): _reconstruct,
    ("numpy.core.numeric", "_frombuffer"): _frombuffer,
    ("numpy._core.numeric", "_frombuffer"): _frombuffer,
    ("numpy", "ndarray"): NDARRAY,
    ("numpy", "dtype"): _dtype,
    ("_codecs", "encode"): _encode,
}

class SafeUnpickler(pickle.Unpickler):
    def find_class(self, module, name):
        found = ALLOWED.get((module, name))
        if found is None:
            raise RefusedGlobal(f"{module}.{name}")
        return found

    def persistent_load(self, pid):
        raise pickle.UnpicklingError("persistent ids are refused")

def limits(file_bytes):
    """(elements, nodes) a file of this size may produce: the absolute limits, and no more
    than MAX_EXPANSION times the file's own size (real files hold their data; only shared
    references can make a small file big)."""
    budget = MAX_EXPANSION * file_bytes + (1 << 24)
    return min(MAX_ELEMENTS, budget // 8), min(MAX_NODES, budget // 64)

def convert(root, where, file_bytes):
    """Plain nodes for a loaded object: (root index, table). Each object is converted once
    and referred to by index after; sizes count every reference, and the limits stop a file
    as soon as it passes one (a "billion laughs" of shared lists stops in microseconds)."""
    table, sizes, index, keep = [], [], {}, []
    max_elements, max_nodes = limits(file_bytes)

    def short(at):
        return at if len(at) <= 80 else at[:40] + "..." + at[-37:]

    def add(node, elements, nodes, at):
        at = short(at)
        if elements > max_elements:
            raise Refused(f"{at}: holds more than {max_elements} array elements (counting every reference), the limit for a file of {file_bytes} bytes")
        if nodes > max_nodes:
            raise Refused(f"{at}: holds more than {max_nodes} values (counting every reference), the limit for a file of {file_bytes} bytes")
        table.append(node)
        sizes.append((elements, nodes))
        return len(table) - 1

    def visit(obj, at, depth):
        key = id(obj)
        if key in index:
            i = index[key]
            if i is None:
                raise Refused(f"{short(at)}: refers to itself")
            return i
        if depth > MAX_DEPTH:
            raise Refused(f"{short(at)}: nested deeper than {MAX_DEPTH} levels")
        index[key] = None
        keep.append(obj)  # keeps ids unique while the table is built
        if isinstance(obj, ArraySpec):
            if obj.array is None:
                raise Refused(f"{short(at)}: an array without contents (no BUILD)")
            obj = obj.array
        if isinstance(obj, np.ndarray):
            d = obj.dtype
            if not simple_dtype(d):
                raise Refused(f"{short(at)}: array of dtype {d} refused (only plain numeric arrays may be loaded)")
            if obj.size > max_elements:
                raise Refused(f"{short(at)}: array of shape {obj.shape} has {obj.size} elements, more than the limit of {max_elements} for a file of {file_bytes} bytes")
            data = np.ascontiguousarray(obj, dtype="<f8").tobytes()
            i = add(("array", (d.str, list(obj.shape), data)), obj.size, 1, at)
        elif isinstance(obj, dict):
            items, elements, nodes = [], 0, 1
            for k, v in obj.items():
                if not isinstance(k, str):
                    raise Refused(f"{short(at)}: dict key {k!r} is not a string")
                j = visit(v, f"{at}[{k!r}]", depth + 1)
                items.append((k, j))
                elements += sizes[j][0]
                nodes += sizes[j][1]
                if elements > max_elements or nodes > max_nodes:
                    break
            i = add(("dict", items), elements, nodes, at)
        elif isinstance(obj, (list, tuple)):
            items, elements, nodes = [], 0, 1
            for n, v in enumerate(obj):
                j = visit(v, f"{at}[{n}]", depth + 1)
                items.append(j)
                elements += sizes[j][0]
                nodes += sizes[j][1]
                if elements > max_elements or nodes > max_nodes:
                    break
            i = add(("list", items), elements, nodes, at)
        elif obj is None:
            i = add(("none", None), 0, 1, at)
        elif isinstance(obj, (bool, np.bool_)):
            i = add(("bool", bool(obj)), 0, 1, at)
        elif isinstance(obj, (int, np.integer)):
            v = int(obj)
            if not -(1 << 63) <= v < (1 << 63):
                raise Refused(f"{short(at)}: integer with {v.bit_length()} bits does not fit 64 bits")
            i = add(("int", v), 0, 1, at)
        elif isinstance(obj, (float, np.floating)):
            i = add(("float", float(obj)), 0, 1, at)
        elif isinstance(obj, str):
            i = add(("str", obj), 0, 1, at)
        else:
            raise Refused(f"{short(at)}: value of type {type(obj).__name__} refused")
        index[key] = i
        return i

    return (visit(root, where, 0), table)

KINDS = [(stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
         (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
         (stat.S_ISSOCK, "a socket")]

def read_input(path, starts=None):
    """The whole of the regular file at `path`, at most MAX_FILE_BYTES, whatever stat says (a
    link to /dev/zero says 0): a FIFO, a device or a folder is refused at once, by kind
    (O_NONBLOCK: opening a FIFO would otherwise wait for a writer forever). `starts(head)`,
    given, checks the file's first bytes once they are read, so a file of another kind (900 MB
    of zeros) is refused before the rest of it is."""
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            kind = next((k for test, k in KINDS if test(st.st_mode)), "not a regular file")
            raise Refused(f"is {kind}; expected a regular file")
        if st.st_size > MAX_FILE_BYTES:
            # Said at once: a file that says it is too large is not read up to the limit first.
            raise Refused(f"file holds more than {MAX_FILE_BYTES} bytes, the limit")
        # In pieces: a signal is handled between two reads, never after a gigabyte's.
        raw = bytearray()
        while len(raw) <= MAX_FILE_BYTES:
            piece = os.read(fd, 1 << 24)
            if not piece:
                break
            if starts is not None and not raw:
                starts(bytes(piece[:16]))
            raw += piece
    finally:
        os.close(fd)
    if len(raw) > MAX_FILE_BYTES:
        raise Refused(f"file holds more than {MAX_FILE_BYTES} bytes, the limit")
    return raw  # a bytearray: its readers take one as they take bytes, without a second copy

MEMO_PUTS = {"PUT", "BINPUT", "LONG_BINPUT"}
MEMO_GETS = {"GET", "BINGET", "LONG_BINGET"}

def check_memo(raw):
    """A pickle's memo indices, read from its opcodes before it is unpickled: each put is at
    most the count of entries so far (as a pickler numbers them) and each get refers to one,
    so the unpickler's memo table, which grows to the largest index, stays as small as the
    file's own entries (a 9-byte pickle putting at index 2^27 took 2.1 GB)."""
    # The whole stream is read first (a malformed one raises ValueError, "not a readable
    # pickle"), so a file that is no pickle at all is not reported as a memo bomb.
    entries, wrong = 0, None
    for n, (op, arg, at) in enumerate(pickletools.genops(raw)):
        if n >= MAX_OPCODES:
            raise Refused(f"holds more than {MAX_OPCODES} pickle opcodes, the limit")
        if op.name == "MEMOIZE":
            entries += 1
        elif op.name in MEMO_PUTS:
            if int(arg) > entries and wrong is None:
                wrong = f"memo index {arg} at byte {at} skips past the {entries} entries so far"
            entries = max(entries, int(arg) + 1)
        elif op.name in MEMO_GETS and int(arg) >= entries and wrong is None:
            wrong = f"memo index {arg} at byte {at} refers to no entry ({entries} so far)"
    if wrong:
        raise Refused(wrong)

# The opcodes a pickle may start with (protocol 2 and later: PROTO; 0 and 1: any opcode).
PICKLE_FIRST = {op.code.encode("latin-1") for op in pickletools.opcodes}

def pickle_start(head):
    if not head or head[:1] not in PICKLE_FIRST:
        raise Refused(f"not a pickle: it starts with bytes {head[:8].hex(' ')}, which no pickle opcode is")

def npz_start(head):
    if not head.startswith(b"PK"):
        raise Refused(f"not an .npz (a zip): it starts with bytes {head[:8].hex(' ')}")

def load_pickle(path):
    try:
        raw = read_input(path, pickle_start)
        size = len(raw)
        try:
            check_memo(raw)
            obj = SafeUnpickler(io.BytesIO(raw)).load()
        except RefusedGlobal as e:
            return ("refused_global", str(e))
        except Refused as e:
            return ("refused", str(e))
        except RecursionError:
            return ("refused", f"nested too deeply to load")
        except Exception as e:
            return ("unpickle_error", f"not a readable pickle ({type(e).__name__}: {e})")
        return ("ok", convert(obj, "pickle", size))
    except Refused as e:
        return ("refused", str(e))
    except RecursionError:
        return ("refused", "nested too deeply to load")
    except MemoryError:
        return ("refused", "ran out of memory while loading")

def read_npy(f, declared, what):
    """One array from an open .npy stream whose content is `declared` bytes long: the header
    is checked before anything is allocated, and no more than the header promises is read."""
    version = np.lib.format.read_magic(f)
    if version == (1, 0):
        shape, fortran, dtype = np.lib.format.read_array_header_1_0(f)
    elif version in ((2, 0), (3, 0)):
        shape, fortran, dtype = np.lib.format.read_array_header_2_0(f)
    else:
        raise Refused(f"{what}: .npy format version {version} is not supported")
    _checked_dtype(dtype, what)
    count = 1
    for n in shape:
        count *= n
    if count > MAX_ELEMENTS:
        raise Refused(f"{what}: array of shape {shape} has {count} elements, more than the limit of {MAX_ELEMENTS}")
    nbytes = count * dtype.itemsize
    if nbytes > declared:
        raise Refused(f"{what}: header claims {nbytes} bytes of data, the entry holds {declared}")
    data = f.read(nbytes)
    if len(data) != nbytes:
        raise Refused(f"{what}: truncated: {len(data)} of {nbytes} bytes")
    return np.frombuffer(data, dtype=dtype).reshape(shape, order="F" if fortran else "C")

def array_node(a, what):
    return convert(a, what, a.nbytes)[1][0]

def load_npz(path):
    return parse_npz(read_input(path, npz_start))

def parse_npz(raw):
    """An .npz's arrays from its bytes (read by the caller through its bounded reader)."""
    size = len(raw)
    most = min(MAX_ELEMENTS * 8, MAX_NPZ_EXPANSION * size + (1 << 24))
    out, total = [], 0
    with zipfile.ZipFile(io.BytesIO(raw)) as z:
        infos = z.infolist()
        if len(infos) > MAX_NPZ_MEMBERS:
            raise Refused(f"holds {len(infos)} entries, more than the limit of {MAX_NPZ_MEMBERS}")
        for info in infos:
            key = info.filename[:-4] if info.filename.endswith(".npy") else info.filename
            # The sizes the zip declares bound what is decompressed (zipfile stops there), so
            # they are checked before a byte is inflated.
            total += info.file_size
            if total > most:
                raise Refused(f"entries expand to more than {most} bytes, the limit for a file of {size} bytes")
            with z.open(info) as f:
                out.append((key, array_node(read_npy(f, info.file_size, key), key)))
    return out

def load_npy(path):
    raw = read_input(path)
    return array_node(read_npy(io.BytesIO(raw), len(raw), os.path.basename(path)), "array")

def build(node):
    tag, payload = node
    if tag == "array":
        dtype, shape, data = payload
        return np.frombuffer(data, dtype="<f8").reshape(shape).astype(np.dtype(dtype))
    if tag == "dict":
        return {k: build(v) for k, v in payload}
    if tag == "list":
        return [build(v) for v in payload]
    return payload

class CompatPickler(pickle._Pickler):
    """Writes numpy's helpers under numpy 1's module names (numpy.core.multiarray), which
    numpy 2 still resolves: a file numpy 2 writes as-is names numpy._core, which numpy 1.x
    (CS285's own environment) cannot import."""

    def save_global(self, obj, name=None):
        module = getattr(obj, "__module__", None) or ""
        if self.proto >= 4 and module.startswith("numpy._core"):
            self.save(module.replace("numpy._core", "numpy.core", 1))
            self.save(name or obj.__qualname__)
            self.write(pickle.STACK_GLOBAL)
            self.memoize(obj)
            return
        super().save_global(obj, name)

def dump_pickle(node):
    buf = io.BytesIO()
    CompatPickler(buf, protocol=4).dump(build(node))
    return buf.getvalue()

def dump_npz(items):
    buf = io.BytesIO()
    np.savez(buf, **{k: build(v) for k, v in items})
    return buf.getvalue()

def versions():
    import importlib.metadata as md
    out = {"python": sys.version.split()[0], "executable": sys.executable, "prefix": sys.prefix}
    for name in ("mujoco", "gymnasium", "numpy"):
        try:
            out[name] = md.version(name)
        except Exception:
            out[name] = ""
    out["openblas"] = openblas()
    try:
        import gymnasium, os
        out["gymnasium_assets"] = os.path.join(os.path.dirname(gymnasium.__file__), "envs", "mujoco", "assets")
    except Exception:
        out["gymnasium_assets"] = ""
    return out

def openblas():
    """numpy's bundled OpenBLAS as this process runs it ("SkylakeX kernel, 1 thread"), or ""
    where numpy has none (a numpy built on another BLAS)."""
    import ctypes, glob, os
    try:
        import numpy as np
    except Exception:
        return ""
    libs = os.path.join(os.path.dirname(os.path.dirname(np.__file__)), "numpy.libs")
    found = glob.glob(os.path.join(libs, "libscipy_openblas64_*.so"))
    if len(found) != 1:
        return ""
    try:
        lib = ctypes.CDLL(found[0])
        lib.scipy_openblas_get_corename64_.restype = ctypes.c_char_p
        n = lib.scipy_openblas_get_num_threads64_()
        name = lib.scipy_openblas_get_corename64_().decode()
    except (OSError, AttributeError):  # another build of OpenBLAS: doctor's other lines still count
        return ""
    return f"{name} kernel, {n} thread{'' if n == 1 else 's'}"

def ffmpeg_exe():
    import imageio_ffmpeg
    return imageio_ffmpeg.get_ffmpeg_exe()
