//! oneDNN's 2-D convolutions for burn-flex, opt-in and loaded at run time (issue 18).
//!
//! Why: a ResNet-18 training step on the CPU is three quarters convolutions, and ours are
//! im2col + GEMM (`vendor/burn-flex/src/ops/conv2d_gemm.rs`) — the copies into the column
//! matrix, the GEMM's packing and the `gemm` crate's kernels. PyTorch runs the same layers on
//! oneDNN's direct-convolution kernels over channel-blocked layouts (`jit:avx512_core`,
//! `ONEDNN_VERBOSE=1` shows them), which on the 2-core Xeon here take about 0.85 s of a b = 8
//! step where our GEMMs alone take 1.3 s. With PyTorch's own oneDNN turned off
//! (`torch.backends.mkldnn.enabled = False`, im2col + GEMM like ours) PyTorch trains at 0.65× of
//! itself: the gap of issue 18 is the algorithm, not the GEMM crate.
//!
//! How: `libdnnl.so.2` (Debian's `libdnnl2`, oneDNN 2.x, C API) is opened with `dlopen` when
//! [`enable`] is called, so nothing is linked at build time and a machine without oneDNN builds
//! and runs everything on the GEMM path. The tensors stay NCHW; each call reorders its inputs
//! into the layouts the kernels ask for (`format_tag::any`) and its output back, as PyTorch
//! does. Primitives are created once per shape and direction and cached.
//!
//! What it costs: oneDNN splits its work over OpenMP threads, and its weight gradient sums the
//! batch's contributions per thread, so results are deterministic for a given thread count but
//! differ, in the last bits, between thread counts and from the GEMM path. That is why it is
//! off by default (the project promises byte-identical output whatever the thread count).

use std::collections::HashMap;
use std::ffi::c_void;
use std::fmt;
use std::mem::MaybeUninit;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, OnceLock};

/// `sizeof(dnnl_memory_desc_t)` and `sizeof(dnnl_convolution_desc_t)` of oneDNN 2.x's C API
/// (stable within `libdnnl.so.2`; read off `dnnl_types.h` 2.6 with a C compiler). Both are only
/// ever filled in and read by the library itself.
const MEMORY_DESC_BYTES: usize = 696;
const CONV_DESC_BYTES: usize = 5976;

#[repr(C, align(8))]
#[derive(Clone, Copy)]
struct MemoryDesc([u8; MEMORY_DESC_BYTES]);

#[repr(C, align(8))]
struct ConvDesc([u8; CONV_DESC_BYTES]);

/// `dnnl_exec_arg_t`.
#[repr(C)]
struct ExecArg {
    arg: i32,
    memory: Handle,
}

type Handle = *mut c_void;
type Status = i32;
type Dims = [i64; 12];

// dnnl_types.h 2.x.
const F32: i32 = 3;
const TAG_ANY: i32 = 1;
const TAG_X: i32 = 2; // 1-D plain
const TAG_NCHW: i32 = 5; // also oihw
const CPU: i32 = 1;
const STREAM_DEFAULT: u32 = 1;
const FORWARD_TRAINING: i32 = 64;
const CONVOLUTION_DIRECT: i32 = 1;
const QUERY_SRC: i32 = 129;
const QUERY_DIFF_SRC: i32 = 130;
const QUERY_WEIGHTS: i32 = 131;
const QUERY_DIFF_WEIGHTS: i32 = 132;
const QUERY_DST: i32 = 133;
const QUERY_DIFF_DST: i32 = 134;
const ARG_SRC: i32 = 1;
const ARG_DST: i32 = 17;
const ARG_WEIGHTS: i32 = 33;
const ARG_BIAS: i32 = 41;
const ARG_DIFF_SRC: i32 = 129;
const ARG_DIFF_DST: i32 = 145;
const ARG_DIFF_WEIGHTS: i32 = 161;
const ARG_FROM: i32 = 1;
const ARG_TO: i32 = 17;
/// `DNNL_MEMORY_ALLOCATE`: let the library allocate the buffer.
const ALLOCATE: Handle = usize::MAX as Handle;

/// The shared library oneDNN 2.x installs (`apt install libdnnl2`).
pub const LIBRARY: &str = "libdnnl.so.2";

/// Why oneDNN could not run a convolution.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Error(String);

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Error {}

type Fwd = unsafe extern "C" fn(
    *mut ConvDesc,
    i32,
    i32,
    *const MemoryDesc,
    *const MemoryDesc,
    *const MemoryDesc,
    *const MemoryDesc,
    *const i64,
    *const i64,
    *const i64,
) -> Status;
type BwdData = unsafe extern "C" fn(
    *mut ConvDesc,
    i32,
    *const MemoryDesc,
    *const MemoryDesc,
    *const MemoryDesc,
    *const i64,
    *const i64,
    *const i64,
) -> Status;
type BwdWeights = unsafe extern "C" fn(
    *mut ConvDesc,
    i32,
    *const MemoryDesc,
    *const MemoryDesc,
    *const MemoryDesc,
    *const MemoryDesc,
    *const i64,
    *const i64,
    *const i64,
) -> Status;

/// The C API's entry points this crate calls, resolved once from the library.
struct Api {
    engine_create: unsafe extern "C" fn(*mut Handle, i32, usize) -> Status,
    stream_create: unsafe extern "C" fn(*mut Handle, Handle, u32) -> Status,
    stream_wait: unsafe extern "C" fn(Handle) -> Status,
    md_init_by_tag: unsafe extern "C" fn(*mut MemoryDesc, i32, *const i64, i32, i32) -> Status,
    md_equal: unsafe extern "C" fn(*const MemoryDesc, *const MemoryDesc) -> i32,
    conv_fwd: Fwd,
    conv_bwd_data: BwdData,
    conv_bwd_weights: BwdWeights,
    pd_create: unsafe extern "C" fn(*mut Handle, *const c_void, Handle, Handle, Handle) -> Status,
    pd_query_md: unsafe extern "C" fn(Handle, i32, i32) -> *const MemoryDesc,
    primitive_create: unsafe extern "C" fn(*mut Handle, Handle) -> Status,
    primitive_execute: unsafe extern "C" fn(Handle, Handle, i32, *const ExecArg) -> Status,
    memory_create: unsafe extern "C" fn(*mut Handle, *const MemoryDesc, Handle, Handle) -> Status,
    memory_destroy: unsafe extern "C" fn(Handle) -> Status,
    reorder_pd_create:
        unsafe extern "C" fn(*mut Handle, *const MemoryDesc, Handle, *const MemoryDesc, Handle, Handle) -> Status,
    /// libgomp's, found through libdnnl's dependencies: oneDNN's thread count is OpenMP's.
    omp_set_num_threads: Option<unsafe extern "C" fn(i32)>,
    _lib: libloading::Library,
}

impl Api {
    fn load() -> Result<Api, Error> {
        // SAFETY: loading oneDNN runs its (and libgomp's) initialisers, which have no
        // preconditions; every symbol below is declared with the signature of dnnl.h 2.x.
        unsafe {
            let lib = libloading::Library::new(LIBRARY).map_err(|e| {
                // libloading's message names the library already ("libdnnl.so.2: cannot open …").
                Error(format!("oneDNN is not installed ({e}); on Debian or Ubuntu: apt install libdnnl2"))
            })?;
            macro_rules! sym {
                ($name:literal) => {
                    *lib.get(concat!($name, "\0").as_bytes())
                        .map_err(|e| Error(format!("{LIBRARY} has no {}: {e} (oneDNN 2.x expected)", $name)))?
                };
            }
            let omp_set_num_threads = lib.get(b"omp_set_num_threads\0").ok().map(|s| *s);
            Ok(Api {
                engine_create: sym!("dnnl_engine_create"),
                stream_create: sym!("dnnl_stream_create"),
                stream_wait: sym!("dnnl_stream_wait"),
                md_init_by_tag: sym!("dnnl_memory_desc_init_by_tag"),
                md_equal: sym!("dnnl_memory_desc_equal"),
                conv_fwd: sym!("dnnl_convolution_forward_desc_init"),
                conv_bwd_data: sym!("dnnl_convolution_backward_data_desc_init"),
                conv_bwd_weights: sym!("dnnl_convolution_backward_weights_desc_init"),
                pd_create: sym!("dnnl_primitive_desc_create"),
                pd_query_md: sym!("dnnl_primitive_desc_query_md"),
                primitive_create: sym!("dnnl_primitive_create"),
                primitive_execute: sym!("dnnl_primitive_execute"),
                memory_create: sym!("dnnl_memory_create"),
                memory_destroy: sym!("dnnl_memory_destroy"),
                reorder_pd_create: sym!("dnnl_reorder_primitive_desc_create"),
                omp_set_num_threads,
                _lib: lib,
            })
        }
    }
}

fn check(status: Status, what: &str) -> Result<(), Error> {
    if status == 0 { Ok(()) } else { Err(Error(format!("oneDNN: {what} failed (dnnl_status_t {status})"))) }
}

/// One 2-D convolution's geometry, NCHW activations and OIHW weights, groups 1, dilation 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Conv2d {
    pub batch: usize,
    pub c_in: usize,
    pub h_in: usize,
    pub w_in: usize,
    pub c_out: usize,
    pub k_h: usize,
    pub k_w: usize,
    pub h_out: usize,
    pub w_out: usize,
    pub stride: [usize; 2],
    /// Top and left padding; the bottom and right ones follow from the output size.
    pub pad_begin: [usize; 2],
    pub bias: bool,
}

impl Conv2d {
    /// Elements of x.
    pub fn x_len(&self) -> usize {
        self.batch * self.c_in * self.h_in * self.w_in
    }
    /// Elements of the weights.
    pub fn w_len(&self) -> usize {
        self.c_out * self.c_in * self.k_h * self.k_w
    }
    /// Elements of y.
    pub fn y_len(&self) -> usize {
        self.batch * self.c_out * self.h_out * self.w_out
    }
    fn dims(v: &[usize]) -> Dims {
        let mut d = [0i64; 12];
        for (d, &v) in d.iter_mut().zip(v) {
            *d = v as i64;
        }
        d
    }
    fn strides(&self) -> Dims {
        Self::dims(&self.stride)
    }
    fn pad_l(&self) -> Dims {
        Self::dims(&self.pad_begin)
    }
    /// Bottom/right padding such that (in + l + r − k) / s + 1 = out, which oneDNN checks.
    fn pad_r(&self) -> Dims {
        let r = |out: usize, s: usize, k: usize, input: usize, l: usize| {
            ((out as i64 - 1) * s as i64 + k as i64 - input as i64 - l as i64).max(0)
        };
        let mut d = [0i64; 12];
        d[0] = r(self.h_out, self.stride[0], self.k_h, self.h_in, self.pad_begin[0]);
        d[1] = r(self.w_out, self.stride[1], self.k_w, self.w_in, self.pad_begin[1]);
        d
    }
}

#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug)]
enum Dir {
    Forward,
    BackwardData,
    BackwardWeights,
}

/// One argument of a primitive: the caller's plain buffer, and where the kernel wants a
/// blocked layout instead, a library-owned buffer in it with the reorder between them.
struct Slot {
    arg: i32,
    user: MemoryDesc,
    input: bool,
    blocked: Option<(Handle, Handle)>,
}

struct Op {
    primitive: Handle,
    slots: Vec<Slot>,
}

struct Engine {
    api: Api,
    engine: Handle,
    stream: Handle,
    /// Forward descriptors, also the hints the backward ones are created from.
    forward_pds: HashMap<Conv2d, Handle>,
    ops: HashMap<(Conv2d, Dir), Op>,
}

// SAFETY: oneDNN's engine, stream, descriptors and primitives may be used from any thread; the
// Mutex around the Engine lets one thread at a time reach them.
unsafe impl Send for Engine {}

static ENGINE: OnceLock<Result<Mutex<Engine>, Error>> = OnceLock::new();
static ENABLED: AtomicBool = AtomicBool::new(false);

fn engine() -> Result<&'static Mutex<Engine>, Error> {
    ENGINE
        .get_or_init(|| {
            let api = Api::load()?;
            let (mut engine, mut stream) = (std::ptr::null_mut(), std::ptr::null_mut());
            // SAFETY: out-pointers to locals; the engine outlives the stream (both live forever).
            unsafe {
                check((api.engine_create)(&mut engine, CPU, 0), "dnnl_engine_create")?;
                check((api.stream_create)(&mut stream, engine, STREAM_DEFAULT), "dnnl_stream_create")?;
            }
            Ok(Mutex::new(Engine { api, engine, stream, forward_pds: HashMap::new(), ops: HashMap::new() }))
        })
        .as_ref()
        .map_err(Clone::clone)
}

/// Routes burn-flex's f32 2-D convolutions (groups 1, dilation 1) to oneDNN from now on, or
/// says why it cannot (`libdnnl.so.2` missing or not oneDNN 2.x).
pub fn enable() -> Result<(), Error> {
    engine()?;
    ENABLED.store(true, Ordering::Relaxed);
    Ok(())
}

/// Back to the GEMM path.
pub fn disable() {
    ENABLED.store(false, Ordering::Relaxed);
}

/// Whether [`enable`] succeeded and [`disable`] has not been called since.
pub fn enabled() -> bool {
    ENABLED.load(Ordering::Relaxed)
}

impl Engine {
    fn md(&self, dims: &[usize], tag: i32) -> Result<MemoryDesc, Error> {
        let mut md = MemoryDesc([0; MEMORY_DESC_BYTES]);
        let d = Conv2d::dims(dims);
        // SAFETY: `md` is a writable descriptor; `d` holds `dims.len()` dimensions.
        check(
            unsafe { (self.api.md_init_by_tag)(&mut md, dims.len() as i32, d.as_ptr(), F32, tag) },
            "dnnl_memory_desc_init_by_tag",
        )?;
        Ok(md)
    }

    fn pd(&self, desc: &ConvDesc, hint: Handle) -> Result<Handle, Error> {
        let mut pd = std::ptr::null_mut();
        // SAFETY: `desc` was initialised by a dnnl_convolution_*_desc_init; `hint` is null or a
        // live forward descriptor.
        check(
            unsafe {
                (self.api.pd_create)(
                    &mut pd,
                    desc as *const ConvDesc as *const c_void,
                    std::ptr::null_mut(),
                    self.engine,
                    hint,
                )
            },
            "dnnl_primitive_desc_create (no kernel for this convolution)",
        )?;
        Ok(pd)
    }

    fn forward_pd(&mut self, c: &Conv2d) -> Result<Handle, Error> {
        if let Some(&pd) = self.forward_pds.get(c) {
            return Ok(pd);
        }
        let x = self.md(&[c.batch, c.c_in, c.h_in, c.w_in], TAG_ANY)?;
        let w = self.md(&[c.c_out, c.c_in, c.k_h, c.k_w], TAG_ANY)?;
        let y = self.md(&[c.batch, c.c_out, c.h_out, c.w_out], TAG_ANY)?;
        let b = self.md(&[c.c_out], TAG_X)?;
        let mut desc = ConvDesc([0; CONV_DESC_BYTES]);
        let (s, l, r) = (c.strides(), c.pad_l(), c.pad_r());
        // SAFETY: every pointer is to a live local of the declared type.
        check(
            unsafe {
                (self.api.conv_fwd)(
                    &mut desc,
                    FORWARD_TRAINING,
                    CONVOLUTION_DIRECT,
                    &x,
                    &w,
                    if c.bias { &b } else { std::ptr::null() },
                    &y,
                    s.as_ptr(),
                    l.as_ptr(),
                    r.as_ptr(),
                )
            },
            "dnnl_convolution_forward_desc_init",
        )?;
        let pd = self.pd(&desc, std::ptr::null_mut())?;
        self.forward_pds.insert(*c, pd);
        Ok(pd)
    }

    fn slot(&self, pd: Handle, query: i32, arg: i32, user: MemoryDesc, input: bool) -> Result<Slot, Error> {
        let api = &self.api;
        // SAFETY: `pd` is a live descriptor; the md it returns lives as long as it does.
        let want = unsafe { (api.pd_query_md)(pd, query, 0) };
        if want.is_null() {
            return Err(Error(format!("oneDNN: the primitive has no memory for query {query}")));
        }
        // SAFETY: both descriptors are initialised.
        if unsafe { (api.md_equal)(&user, want) } != 0 {
            return Ok(Slot { arg, user, input, blocked: None });
        }
        let (mut mem, mut rpd, mut reorder) = (std::ptr::null_mut(), std::ptr::null_mut(), std::ptr::null_mut());
        let (from, to) = if input { (&user as *const MemoryDesc, want) } else { (want, &user as *const MemoryDesc) };
        // SAFETY: descriptors as above; out-pointers to locals; the buffer and the reorder are
        // cached with the primitive and never freed.
        unsafe {
            check((api.memory_create)(&mut mem, want, self.engine, ALLOCATE), "dnnl_memory_create")?;
            check(
                (api.reorder_pd_create)(&mut rpd, from, self.engine, to, self.engine, std::ptr::null_mut()),
                "dnnl_reorder_primitive_desc_create",
            )?;
            check((api.primitive_create)(&mut reorder, rpd), "dnnl_primitive_create (reorder)")?;
        }
        Ok(Slot { arg, user, input, blocked: Some((mem, reorder)) })
    }

    /// Builds and caches the primitive of `c` in direction `dir` on first use.
    fn prepare(&mut self, c: &Conv2d, dir: Dir) -> Result<(), Error> {
        if !self.ops.contains_key(&(*c, dir)) {
            let op = self.build(c, dir)?;
            self.ops.insert((*c, dir), op);
        }
        Ok(())
    }

    fn build(&mut self, c: &Conv2d, dir: Dir) -> Result<Op, Error> {
        let fwd = self.forward_pd(c)?;
        let x_dims = [c.batch, c.c_in, c.h_in, c.w_in];
        let w_dims = [c.c_out, c.c_in, c.k_h, c.k_w];
        let y_dims = [c.batch, c.c_out, c.h_out, c.w_out];
        let (x, w, y) = (self.md(&x_dims, TAG_NCHW)?, self.md(&w_dims, TAG_NCHW)?, self.md(&y_dims, TAG_NCHW)?);
        let (s, l, r) = (c.strides(), c.pad_l(), c.pad_r());
        let any = |e: &Engine, d: &[usize]| e.md(d, TAG_ANY);
        let mut desc = ConvDesc([0; CONV_DESC_BYTES]);
        let (pd, slots) = match dir {
            Dir::Forward => {
                let mut slots = vec![
                    self.slot(fwd, QUERY_SRC, ARG_SRC, x, true)?,
                    self.slot(fwd, QUERY_WEIGHTS, ARG_WEIGHTS, w, true)?,
                ];
                if c.bias {
                    slots.push(Slot { arg: ARG_BIAS, user: self.md(&[c.c_out], TAG_X)?, input: true, blocked: None });
                }
                slots.push(self.slot(fwd, QUERY_DST, ARG_DST, y, false)?);
                (fwd, slots)
            }
            Dir::BackwardData => {
                let (xa, wa, ya) = (any(self, &x_dims)?, any(self, &w_dims)?, any(self, &y_dims)?);
                // SAFETY: pointers to live locals of the declared types.
                check(
                    unsafe {
                        (self.api.conv_bwd_data)(
                            &mut desc,
                            CONVOLUTION_DIRECT,
                            &xa,
                            &wa,
                            &ya,
                            s.as_ptr(),
                            l.as_ptr(),
                            r.as_ptr(),
                        )
                    },
                    "dnnl_convolution_backward_data_desc_init",
                )?;
                let pd = self.pd(&desc, fwd)?;
                let slots = vec![
                    self.slot(pd, QUERY_DIFF_DST, ARG_DIFF_DST, y, true)?,
                    self.slot(pd, QUERY_WEIGHTS, ARG_WEIGHTS, w, true)?,
                    self.slot(pd, QUERY_DIFF_SRC, ARG_DIFF_SRC, x, false)?,
                ];
                (pd, slots)
            }
            Dir::BackwardWeights => {
                let (xa, wa, ya) = (any(self, &x_dims)?, any(self, &w_dims)?, any(self, &y_dims)?);
                // SAFETY: pointers to live locals of the declared types; no bias gradient
                // (burn computes it apart, as a sum of the output gradient).
                check(
                    unsafe {
                        (self.api.conv_bwd_weights)(
                            &mut desc,
                            CONVOLUTION_DIRECT,
                            &xa,
                            &wa,
                            std::ptr::null(),
                            &ya,
                            s.as_ptr(),
                            l.as_ptr(),
                            r.as_ptr(),
                        )
                    },
                    "dnnl_convolution_backward_weights_desc_init",
                )?;
                let pd = self.pd(&desc, fwd)?;
                let slots = vec![
                    self.slot(pd, QUERY_SRC, ARG_SRC, x, true)?,
                    self.slot(pd, QUERY_DIFF_DST, ARG_DIFF_DST, y, true)?,
                    self.slot(pd, QUERY_DIFF_WEIGHTS, ARG_DIFF_WEIGHTS, w, false)?,
                ];
                (pd, slots)
            }
        };
        let mut primitive = std::ptr::null_mut();
        // SAFETY: `pd` is a live descriptor.
        check(unsafe { (self.api.primitive_create)(&mut primitive, pd) }, "dnnl_primitive_create")?;
        Ok(Op { primitive, slots })
    }

    /// Runs `op` on the caller's buffers, given in the order of its slots.
    fn run(&self, op: &Op, buffers: &[*mut f32], threads: usize) -> Result<(), Error> {
        let api = &self.api;
        if let Some(set) = api.omp_set_num_threads {
            // SAFETY: sets this thread's OpenMP thread count, no other effect.
            unsafe { set(threads.clamp(1, i32::MAX as usize) as i32) };
        }
        let mut user_mems = Vec::with_capacity(buffers.len());
        let result = (|| {
            let mut args = Vec::with_capacity(buffers.len());
            for (slot, &buf) in op.slots.iter().zip(buffers) {
                let mut mem = std::ptr::null_mut();
                // SAFETY: `buf` holds the descriptor's elements (checked by the callers); the
                // memory object only borrows it until destroyed below.
                check(
                    unsafe { (api.memory_create)(&mut mem, &slot.user, self.engine, buf as Handle) },
                    "dnnl_memory_create",
                )?;
                user_mems.push(mem);
                match slot.blocked {
                    Some((blocked, reorder)) if slot.input => {
                        let a = [ExecArg { arg: ARG_FROM, memory: mem }, ExecArg { arg: ARG_TO, memory: blocked }];
                        // SAFETY: live reorder and memories of its descriptors.
                        check(unsafe { (api.primitive_execute)(reorder, self.stream, 2, a.as_ptr()) }, "reorder")?;
                        args.push(ExecArg { arg: slot.arg, memory: blocked });
                    }
                    Some((blocked, _)) => args.push(ExecArg { arg: slot.arg, memory: blocked }),
                    None => args.push(ExecArg { arg: slot.arg, memory: mem }),
                }
            }
            // SAFETY: the primitive's arguments, each a memory of the descriptor it asked for.
            check(
                unsafe { (api.primitive_execute)(op.primitive, self.stream, args.len() as i32, args.as_ptr()) },
                "dnnl_primitive_execute",
            )?;
            for (slot, &mem) in op.slots.iter().zip(&user_mems) {
                if let (Some((blocked, reorder)), false) = (slot.blocked, slot.input) {
                    let a = [ExecArg { arg: ARG_FROM, memory: blocked }, ExecArg { arg: ARG_TO, memory: mem }];
                    // SAFETY: as above.
                    check(unsafe { (api.primitive_execute)(reorder, self.stream, 2, a.as_ptr()) }, "reorder")?;
                }
            }
            // SAFETY: a live stream.
            check(unsafe { (api.stream_wait)(self.stream) }, "dnnl_stream_wait")
        })();
        for mem in user_mems {
            // SAFETY: created above, used by nothing once the stream has been waited for.
            unsafe { (api.memory_destroy)(mem) };
        }
        result
    }
}

fn lengths(what: &str, got: usize, want: usize) -> Result<(), Error> {
    if got == want {
        Ok(())
    } else {
        Err(Error(format!("oneDNN convolution: {what} has {got} elements, the geometry needs {want}")))
    }
}

fn with_op(c: &Conv2d, dir: Dir, buffers: &[*mut f32], threads: usize) -> Result<(), Error> {
    let mut engine = engine()?.lock().map_err(|_| Error("oneDNN: engine lock poisoned".into()))?;
    let engine = &mut *engine;
    engine.prepare(c, dir)?;
    let op = &engine.ops[&(*c, dir)];
    engine.run(op, buffers, threads)
}

/// y = conv(x, w) + bias, NCHW / OIHW, on `threads` OpenMP threads. Each output (`y`, `dx`,
/// `dw` below) is written in full when the call returns `Ok`, so it may start uninitialised.
pub fn forward(
    c: &Conv2d,
    threads: usize,
    x: &[f32],
    w: &[f32],
    bias: Option<&[f32]>,
    y: &mut [MaybeUninit<f32>],
) -> Result<(), Error> {
    lengths("x", x.len(), c.x_len())?;
    lengths("weight", w.len(), c.w_len())?;
    lengths("y", y.len(), c.y_len())?;
    if bias.is_some() != c.bias {
        return Err(Error("oneDNN convolution: bias given but not in the geometry, or the reverse".into()));
    }
    let mut bufs = vec![x.as_ptr() as *mut f32, w.as_ptr() as *mut f32];
    if let Some(b) = bias {
        lengths("bias", b.len(), c.c_out)?;
        bufs.push(b.as_ptr() as *mut f32);
    }
    bufs.push(y.as_mut_ptr().cast());
    with_op(c, Dir::Forward, &bufs, threads)
}

/// ∂L/∂x given ∂L/∂y.
pub fn backward_data(
    c: &Conv2d,
    threads: usize,
    w: &[f32],
    dy: &[f32],
    dx: &mut [MaybeUninit<f32>],
) -> Result<(), Error> {
    lengths("weight", w.len(), c.w_len())?;
    lengths("output gradient", dy.len(), c.y_len())?;
    lengths("input gradient", dx.len(), c.x_len())?;
    let c = Conv2d { bias: false, ..*c };
    with_op(&c, Dir::BackwardData, &[dy.as_ptr() as *mut f32, w.as_ptr() as *mut f32, dx.as_mut_ptr().cast()], threads)
}

/// ∂L/∂w given the input and ∂L/∂y.
pub fn backward_weights(
    c: &Conv2d,
    threads: usize,
    x: &[f32],
    dy: &[f32],
    dw: &mut [MaybeUninit<f32>],
) -> Result<(), Error> {
    lengths("x", x.len(), c.x_len())?;
    lengths("output gradient", dy.len(), c.y_len())?;
    lengths("weight gradient", dw.len(), c.w_len())?;
    let c = Conv2d { bias: false, ..*c };
    with_op(
        &c,
        Dir::BackwardWeights,
        &[x.as_ptr() as *mut f32, dy.as_ptr() as *mut f32, dw.as_mut_ptr().cast()],
        threads,
    )
}
