//! ONNX graphs as `vl-gym export` writes them, read and run here: the protobuf messages the
//! export fills (model, graph, nodes, float and int64 tensors, metadata) and the operators it
//! uses (Gemm, elementwise arithmetic with broadcasting, Clip, Min, Max, activations; Reshape,
//! ReduceMin and ReduceMax over one axis and Concat for the station network), on f32. Any other
//! operator, type or layout is refused by name when the graph is read, so a graph that loads
//! runs. Int64 tensors (Reshape's shapes) are held as f32, exact to 2²⁴.

use std::collections::HashMap;

/// A graph ready to run: its steps in order over numbered values, the constants among them.
#[derive(Debug)]
pub struct Graph {
    /// Every value: the constants filled; the input (at `input`) and the steps' outputs empty.
    consts: Vec<Option<Tensor>>,
    steps: Vec<Step>,
    input: usize,
    output: usize,
    /// Observations per input row (the input's second dimension).
    pub n_in: usize,
    /// Actions per output row.
    pub n_out: usize,
    /// The model's metadata (`metadata_props`).
    pub metadata: HashMap<String, String>,
}

#[derive(Clone, Debug, PartialEq)]
struct Tensor {
    shape: Vec<usize>,
    data: Vec<f32>,
}

#[derive(Clone, Copy, Debug)]
enum Op {
    Gemm {
        alpha: f32,
        beta: f32,
        trans_a: bool,
        trans_b: bool,
    },
    Add,
    Sub,
    Mul,
    Div,
    Min,
    Max,
    Clip,
    Tanh,
    Relu,
    Sigmoid,
    LeakyRelu(f32),
    Elu(f32),
    Reshape,
    /// Over one axis (negative: from the end); `keep`: the axis stays, of size 1.
    ReduceMin {
        axis: i64,
        keep: bool,
    },
    ReduceMax {
        axis: i64,
        keep: bool,
    },
    Concat {
        axis: i64,
    },
}

#[derive(Debug)]
struct Step {
    op: Op,
    /// Value indices; `None` for an optional input left out (an empty name).
    inputs: Vec<Option<usize>>,
    output: usize,
}

impl Graph {
    /// Reads the bytes of a `.onnx` file; errors say what is not as the export writes it.
    pub fn parse(bytes: &[u8]) -> Result<Self, String> {
        let mut graph = None;
        let mut metadata = HashMap::new();
        for field in fields(bytes)? {
            match field {
                (7, Field::Bytes(b)) => graph = Some(b),
                (14, Field::Bytes(b)) => {
                    let (mut key, mut value) = (String::new(), String::new());
                    for f in fields(b)? {
                        match f {
                            (1, Field::Bytes(s)) => key = text(s)?,
                            (2, Field::Bytes(s)) => value = text(s)?,
                            _ => {}
                        }
                    }
                    metadata.insert(key, value);
                }
                _ => {}
            }
        }
        let graph = graph.ok_or("no graph in the model")?;
        let (mut nodes, mut inits, mut inputs, mut outputs) = (vec![], vec![], vec![], vec![]);
        for field in fields(graph)? {
            match field {
                (1, Field::Bytes(b)) => nodes.push(b),
                (5, Field::Bytes(b)) => inits.push(tensor(b)?),
                (11, Field::Bytes(b)) => inputs.push(value_info(b)?),
                (12, Field::Bytes(b)) => outputs.push(value_info(b)?),
                _ => {}
            }
        }
        let mut names: HashMap<String, usize> = HashMap::new();
        let mut consts: Vec<Option<Tensor>> = vec![];
        for (name, t) in inits {
            names.insert(name, consts.len());
            consts.push(Some(t));
        }
        // The one input that is not a constant (ONNX lists initialisers among the inputs too).
        let mut free = inputs.into_iter().filter(|(name, ..)| !names.contains_key(name));
        let (in_name, in_type, in_dims) = free.next().ok_or("the graph has no input")?;
        if free.next().is_some() {
            return Err("the graph has more than one input".into());
        }
        let n_in = match (in_type, in_dims.as_slice()) {
            (1, [_, Some(n)]) if *n > 0 => *n,
            _ => return Err(format!("the input {in_name:?} is not float32 [batch, observations]")),
        };
        let input = consts.len();
        names.insert(in_name, input);
        consts.push(None);
        let mut steps = vec![];
        for node in nodes {
            let (op, ins, out) = node_step(node)?;
            let inputs = ins
                .iter()
                .map(|n| match n.as_str() {
                    "" => Ok(None),
                    n => names.get(n).copied().map(Some).ok_or_else(|| format!("{n:?} is used before it is computed")),
                })
                .collect::<Result<Vec<_>, String>>()?;
            check_arity(op, inputs.len())?;
            names.insert(out, consts.len());
            steps.push(Step { op, inputs, output: consts.len() });
            consts.push(None);
        }
        let (out_name, ..) = outputs.first().ok_or("the graph has no output")?;
        let output = *names.get(out_name).ok_or_else(|| format!("the output {out_name:?} is never computed"))?;
        let mut g = Self { consts, steps, input, output, n_in, n_out: 0, metadata };
        // One row through the graph checks every shape; its length is the action's.
        let out = g.run(&vec![0.0; n_in], 1)?;
        g.n_out = out.len();
        if let Some((_, _, dims)) = outputs.first()
            && let [_, Some(n)] = dims.as_slice()
            && *n != g.n_out
        {
            return Err(format!("the output is declared with {n} columns but has {}", g.n_out));
        }
        Ok(g)
    }

    /// The output rows for `rows` input rows of `n_in` values each.
    pub fn run(&self, input: &[f32], rows: usize) -> Result<Vec<f32>, String> {
        if input.len() != rows * self.n_in {
            return Err(format!("expected {rows} rows of {} observations, got {} values", self.n_in, input.len()));
        }
        let mut values: Vec<Option<Tensor>> = vec![None; self.consts.len()];
        values[self.input] = Some(Tensor { shape: vec![rows, self.n_in], data: input.to_vec() });
        for step in &self.steps {
            let value = |i: usize| values[i].as_ref().or(self.consts[i].as_ref()).expect("computed in order");
            let args: Vec<Option<&Tensor>> = step.inputs.iter().map(|i| i.map(value)).collect();
            let out = apply(step.op, &args)?;
            values[step.output] = Some(out);
        }
        Ok(values[self.output].take().or_else(|| self.consts[self.output].clone()).expect("computed").data)
    }
}

/// A node attribute's value, as far as the export writes them: a float, an int or a list of ints.
#[derive(Default)]
struct Attribute {
    float: Option<f32>,
    int: Option<i64>,
    ints: Vec<i64>,
}

/// One node as a step: its operator (attributes read), input names and output name.
fn node_step(node: &[u8]) -> Result<(Op, Vec<String>, String), String> {
    let (mut ins, mut outs, mut op_type, mut domain) = (vec![], vec![], String::new(), String::new());
    let mut attrs: HashMap<String, Attribute> = HashMap::new();
    for f in fields(node)? {
        match f {
            (1, Field::Bytes(s)) => ins.push(text(s)?),
            (2, Field::Bytes(s)) => outs.push(text(s)?),
            (4, Field::Bytes(s)) => op_type = text(s)?,
            (7, Field::Bytes(s)) => domain = text(s)?,
            (5, Field::Bytes(a)) => {
                let (mut name, mut attr) = (String::new(), Attribute::default());
                for f in fields(a)? {
                    match f {
                        (1, Field::Bytes(s)) => name = text(s)?,
                        (2, Field::Fixed32(v)) => attr.float = Some(f32::from_bits(v)),
                        (3, Field::Varint(v)) => attr.int = Some(v as i64),
                        (8, Field::Varint(v)) => attr.ints.push(v as i64),
                        (8, Field::Bytes(p)) => attr.ints.extend(packed_varints(p)?.into_iter().map(|v| v as i64)),
                        _ => {}
                    }
                }
                attrs.insert(name, attr);
            }
            _ => {}
        }
    }
    if !(domain.is_empty() || domain == "ai.onnx") {
        return Err(format!("operator {op_type:?} of domain {domain:?} is not one vl-gym export writes"));
    }
    let [out] = <[String; 1]>::try_from(outs).map_err(|_| format!("a {op_type} node without exactly one output"))?;
    let float = |k: &str, default: f32| attrs.get(k).and_then(|a| a.float).unwrap_or(default);
    let int = |k: &str, default: i64| attrs.get(k).and_then(|a| a.int).unwrap_or(default);
    let flag = |k: &str| int(k, 0) != 0;
    let one_axis = || match attrs.get("axes").map(|a| a.ints.as_slice()) {
        Some(&[axis]) => Ok(axis),
        _ => Err(format!("{op_type} other than over one axis (`axes` of one entry) is not one vl-gym export writes")),
    };
    let op = match op_type.as_str() {
        "Gemm" => Op::Gemm {
            alpha: float("alpha", 1.0),
            beta: float("beta", 1.0),
            trans_a: flag("transA"),
            trans_b: flag("transB"),
        },
        "Add" => Op::Add,
        "Sub" => Op::Sub,
        "Mul" => Op::Mul,
        "Div" => Op::Div,
        "Min" => Op::Min,
        "Max" => Op::Max,
        "Clip" if attrs.contains_key("min") || attrs.contains_key("max") => {
            return Err("Clip with min and max attributes (opset < 11) is not one vl-gym export writes".into());
        }
        "Clip" => Op::Clip,
        "Tanh" => Op::Tanh,
        "Relu" => Op::Relu,
        "Sigmoid" => Op::Sigmoid,
        "LeakyRelu" => Op::LeakyRelu(float("alpha", 0.01)),
        "Elu" => Op::Elu(float("alpha", 1.0)),
        "Reshape" if flag("allowzero") => return Err("Reshape with allowzero is not one vl-gym export writes".into()),
        "Reshape" => Op::Reshape,
        "ReduceMin" => Op::ReduceMin { axis: one_axis()?, keep: int("keepdims", 1) != 0 },
        "ReduceMax" => Op::ReduceMax { axis: one_axis()?, keep: int("keepdims", 1) != 0 },
        "Concat" => Op::Concat { axis: attrs.get("axis").and_then(|a| a.int).ok_or("Concat without its axis")? },
        other => return Err(format!("operator {other:?} is not one vl-gym export writes")),
    };
    Ok((op, ins, out))
}

fn check_arity(op: Op, n: usize) -> Result<(), String> {
    let ok = match op {
        Op::Gemm { .. } => (2..=3).contains(&n),
        Op::Add | Op::Sub | Op::Mul | Op::Div => n == 2,
        Op::Min | Op::Max | Op::Concat { .. } => n >= 1,
        Op::Reshape => n == 2,
        Op::Clip => (1..=3).contains(&n),
        _ => n == 1,
    };
    if ok { Ok(()) } else { Err(format!("{op:?} with {n} inputs")) }
}

/// Runs one operator on its arguments (`None`: an optional input left out).
fn apply(op: Op, args: &[Option<&Tensor>]) -> Result<Tensor, String> {
    let arg = |i: usize| args[i].ok_or_else(|| format!("{op:?}: input {i} is required"));
    let unary = |f: &dyn Fn(f32) -> f32| -> Result<Tensor, String> {
        let x = arg(0)?;
        Ok(Tensor { shape: x.shape.clone(), data: x.data.iter().map(|&v| f(v)).collect() })
    };
    match op {
        Op::Gemm { alpha, beta, trans_a, trans_b } => {
            gemm(arg(0)?, arg(1)?, args.get(2).copied().flatten(), alpha, beta, trans_a, trans_b)
        }
        Op::Add => broadcast(arg(0)?, arg(1)?, |a, b| a + b),
        Op::Sub => broadcast(arg(0)?, arg(1)?, |a, b| a - b),
        Op::Mul => broadcast(arg(0)?, arg(1)?, |a, b| a * b),
        Op::Div => broadcast(arg(0)?, arg(1)?, |a, b| a / b),
        Op::Min | Op::Max => {
            let f = if matches!(op, Op::Min) { f32::min } else { f32::max };
            let mut acc = (*arg(0)?).clone();
            for i in 1..args.len() {
                acc = broadcast(&acc, arg(i)?, f)?;
            }
            Ok(acc)
        }
        Op::Clip => {
            let bound = |i: usize| -> Result<Option<f32>, String> {
                match args.get(i).copied().flatten() {
                    None => Ok(None),
                    Some(t) if t.data.len() == 1 => Ok(Some(t.data[0])),
                    Some(_) => Err("Clip: its bounds must be scalars".into()),
                }
            };
            let (lo, hi) = (bound(1)?.unwrap_or(f32::MIN), bound(2)?.unwrap_or(f32::MAX));
            unary(&|v| v.max(lo).min(hi))
        }
        Op::Tanh => unary(&f32::tanh),
        Op::Relu => unary(&|v| v.max(0.0)),
        Op::Sigmoid => unary(&|v| 1.0 / (1.0 + (-v).exp())),
        Op::LeakyRelu(a) => unary(&|v| if v < 0.0 { a * v } else { v }),
        Op::Elu(a) => unary(&|v| if v < 0.0 { a * (v.exp() - 1.0) } else { v }),
        Op::Reshape => reshape(arg(0)?, arg(1)?),
        Op::ReduceMin { axis, keep } => reduce(arg(0)?, axis, keep, f32::min),
        Op::ReduceMax { axis, keep } => reduce(arg(0)?, axis, keep, f32::max),
        Op::Concat { axis } => {
            let parts = (0..args.len()).map(arg).collect::<Result<Vec<_>, _>>()?;
            concat(&parts, axis)
        }
    }
}

/// `axis` of a tensor of `rank` dimensions as an index (negative: from the end).
fn axis_index(axis: i64, rank: usize) -> Result<usize, String> {
    let a = if axis < 0 { axis + rank as i64 } else { axis };
    usize::try_from(a).ok().filter(|&a| a < rank).ok_or_else(|| format!("axis {axis} of a tensor of rank {rank}"))
}

/// `x` with the dimensions `shape` holds (0: `x`'s own there; −1: what the others leave).
fn reshape(x: &Tensor, shape: &Tensor) -> Result<Tensor, String> {
    let wanted: Vec<i64> = shape.data.iter().map(|&v| v as i64).collect();
    let mut dims = wanted
        .iter()
        .enumerate()
        .map(|(i, &d)| match d {
            0 => x.shape.get(i).copied().ok_or_else(|| format!("Reshape to {wanted:?}: no dimension {i} to keep")),
            -1 => Ok(1),
            d => usize::try_from(d).map_err(|_| format!("Reshape to {wanted:?}")),
        })
        .collect::<Result<Vec<_>, String>>()?;
    let known: usize = dims.iter().product();
    match wanted.iter().filter(|&&d| d == -1).count() {
        0 => {}
        1 if known > 0 && x.data.len() % known == 0 => {
            dims[wanted.iter().position(|&d| d == -1).expect("one")] = x.data.len() / known;
        }
        _ => return Err(format!("Reshape of {:?} to {wanted:?}", x.shape)),
    }
    if dims.iter().product::<usize>() != x.data.len() {
        return Err(format!("Reshape of {:?} to {wanted:?}: the sizes differ", x.shape));
    }
    Ok(Tensor { shape: dims, data: x.data.clone() })
}

/// `x` reduced by `f` over `axis`.
fn reduce(x: &Tensor, axis: i64, keep: bool, f: fn(f32, f32) -> f32) -> Result<Tensor, String> {
    let a = axis_index(axis, x.shape.len())?;
    let (mid, inner) = (x.shape[a], x.shape[a + 1..].iter().product::<usize>());
    if mid == 0 {
        return Err(format!("a reduction over an empty axis of {:?}", x.shape));
    }
    let data = x
        .data
        .chunks(mid * inner)
        .flat_map(|block| (0..inner).map(move |i| (1..mid).fold(block[i], |acc, m| f(acc, block[m * inner + i]))))
        .collect();
    let mut shape = x.shape.clone();
    if keep {
        shape[a] = 1
    } else {
        shape.remove(a);
    }
    Ok(Tensor { shape, data })
}

/// `parts` joined along `axis` (their other dimensions equal).
fn concat(parts: &[&Tensor], axis: i64) -> Result<Tensor, String> {
    let first = parts[0];
    let a = axis_index(axis, first.shape.len())?;
    let same = |t: &Tensor| {
        t.shape.len() == first.shape.len() && (0..t.shape.len()).all(|d| d == a || t.shape[d] == first.shape[d])
    };
    if let Some(t) = parts.iter().find(|t| !same(t)) {
        return Err(format!("Concat of shapes {:?} and {:?} along axis {axis}", first.shape, t.shape));
    }
    let outer: usize = first.shape[..a].iter().product();
    let chunk = |t: &Tensor| t.shape[a..].iter().product::<usize>();
    let mut data = Vec::with_capacity(parts.iter().map(|t| t.data.len()).sum());
    for o in 0..outer {
        for t in parts {
            data.extend_from_slice(&t.data[o * chunk(t)..(o + 1) * chunk(t)]);
        }
    }
    let mut shape = first.shape.clone();
    shape[a] = parts.iter().map(|t| t.shape[a]).sum();
    Ok(Tensor { shape, data })
}

/// `alpha · A' B' + beta · C` with A' = A or Aᵀ and B' = B or Bᵀ (both matrices), C broadcast.
fn gemm(
    a: &Tensor,
    b: &Tensor,
    c: Option<&Tensor>,
    alpha: f32,
    beta: f32,
    ta: bool,
    tb: bool,
) -> Result<Tensor, String> {
    let (&[ar, ac], &[br, bc]) = (a.shape.as_slice(), b.shape.as_slice()) else {
        return Err(format!("Gemm of shapes {:?} and {:?}: both must be matrices", a.shape, b.shape));
    };
    let (m, k) = if ta { (ac, ar) } else { (ar, ac) };
    let (kb, n) = if tb { (bc, br) } else { (br, bc) };
    if k != kb {
        return Err(format!(
            "Gemm of shapes {:?} and {:?} (transA {ta}, transB {tb}): inner sizes differ",
            a.shape, b.shape
        ));
    }
    let mut y = Tensor { shape: vec![m, n], data: vec![0.0; m * n] };
    let mut row = vec![0.0; k];
    for (i, out) in y.data.chunks_mut(n).enumerate() {
        // Row i of A', contiguous; then each output as a dot product with a row of B (transB)
        // or the rows of B summed with row i's weights.
        row.iter_mut().enumerate().for_each(|(p, r)| *r = if ta { a.data[p * ac + i] } else { a.data[i * ac + p] });
        if tb {
            out.iter_mut().zip(b.data.chunks(bc)).for_each(|(o, b_row)| *o = alpha * dot(&row, b_row));
        } else {
            for (&w, b_row) in row.iter().zip(b.data.chunks(bc)) {
                out.iter_mut().zip(b_row).for_each(|(o, v)| *o += alpha * w * v);
            }
        }
    }
    match c {
        Some(c) => broadcast(
            &y,
            &Tensor { shape: c.shape.clone(), data: c.data.iter().map(|v| beta * v).collect() },
            |y, c| y + c,
        ),
        None => Ok(y),
    }
}

/// `a · b` in eight lanes (so that it vectorises).
fn dot(a: &[f32], b: &[f32]) -> f32 {
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f32 = ca.remainder().iter().zip(cb.remainder()).map(|(x, y)| x * y).sum();
    let mut lanes = [0f32; 8];
    for (x, y) in ca.zip(cb) {
        for l in 0..8 {
            lanes[l] += x[l] * y[l];
        }
    }
    lanes.iter().sum::<f32>() + tail
}

/// `f` elementwise under ONNX's (numpy's) multidirectional broadcasting.
fn broadcast(a: &Tensor, b: &Tensor, f: impl Fn(f32, f32) -> f32) -> Result<Tensor, String> {
    let rank = a.shape.len().max(b.shape.len());
    let padded =
        |s: &[usize]| -> Vec<usize> { std::iter::repeat_n(1, rank - s.len()).chain(s.iter().copied()).collect() };
    let (sa, sb) = (padded(&a.shape), padded(&b.shape));
    let shape = sa
        .iter()
        .zip(&sb)
        .map(|(&x, &y)| match (x, y) {
            _ if x == y => Ok(x),
            (1, _) => Ok(y),
            (_, 1) => Ok(x),
            _ => Err(format!("shapes {:?} and {:?} do not broadcast", a.shape, b.shape)),
        })
        .collect::<Result<Vec<_>, String>>()?;
    // Strides of each operand over the output's index, 0 along its broadcast axes.
    let strides = |s: &[usize]| {
        let mut st = vec![0; rank];
        let mut acc = 1;
        for d in (0..rank).rev() {
            st[d] = if s[d] == 1 { 0 } else { acc };
            acc *= s[d];
        }
        st
    };
    let (ta, tb) = (strides(&sa), strides(&sb));
    let total: usize = shape.iter().product();
    let mut data = Vec::with_capacity(total);
    let mut idx = vec![0; rank];
    for _ in 0..total {
        let ia: usize = idx.iter().zip(&ta).map(|(i, s)| i * s).sum();
        let ib: usize = idx.iter().zip(&tb).map(|(i, s)| i * s).sum();
        data.push(f(a.data[ia], b.data[ib]));
        for d in (0..rank).rev() {
            idx[d] += 1;
            if idx[d] < shape[d] {
                break;
            }
            idx[d] = 0;
        }
    }
    Ok(Tensor { shape, data })
}

/// A float32 or int64 tensor: its name and value (raw little-endian bytes, `float_data` or
/// `int64_data`); int64 values are held as f32 and must be exact there.
fn tensor(b: &[u8]) -> Result<(String, Tensor), String> {
    let (mut name, mut dims, mut dtype, mut raw, mut floats) = (String::new(), vec![], 1, None, vec![]);
    let mut ints: Vec<i64> = vec![];
    for f in fields(b)? {
        match f {
            (1, Field::Varint(v)) => dims.push(v),
            (1, Field::Bytes(p)) => dims.extend(packed_varints(p)?),
            (2, Field::Varint(v)) => dtype = v,
            (4, Field::Fixed32(v)) => floats.push(f32::from_bits(v)),
            (4, Field::Bytes(p)) => floats.extend(floats_le(p)?),
            (7, Field::Varint(v)) => ints.push(v as i64),
            (7, Field::Bytes(p)) => ints.extend(packed_varints(p)?.into_iter().map(|v| v as i64)),
            (8, Field::Bytes(s)) => name = text(s)?,
            (9, Field::Bytes(p)) => raw = Some(p),
            (13 | 14, _) => return Err(format!("tensor {name:?}: external data is not one vl-gym export writes")),
            _ => {}
        }
    }
    if dtype != 1 && dtype != 7 {
        return Err(format!("tensor {name:?} is of ONNX type {dtype}, not float32 or int64"));
    }
    let shape = dims
        .iter()
        .map(|&d| usize::try_from(d).map_err(|_| format!("tensor {name:?}: dimension {d}")))
        .collect::<Result<Vec<_>, _>>()?;
    let len = shape
        .iter()
        .try_fold(1usize, |acc, &d| acc.checked_mul(d))
        .ok_or_else(|| format!("tensor {name:?}: too large"))?;
    let data = match (raw, dtype) {
        (Some(p), 1) => floats_le(p)?,
        (None, 1) => floats,
        (raw, _) => {
            if let Some(p) = raw {
                if p.len() % 8 != 0 {
                    return Err(format!("tensor {name:?}: int64 data whose length is not a multiple of 8"));
                }
                ints = p.chunks_exact(8).map(|c| i64::from_le_bytes(c.try_into().expect("8 bytes"))).collect();
            }
            if let Some(v) = ints.iter().find(|v| v.unsigned_abs() > 1 << 24) {
                return Err(format!("tensor {name:?}: int64 value {v} beyond what vl-gym export writes"));
            }
            ints.iter().map(|&v| v as f32).collect()
        }
    };
    if data.len() != len {
        return Err(format!("tensor {name:?} of shape {shape:?} holds {} values", data.len()));
    }
    Ok((name, Tensor { shape, data }))
}

/// A graph input or output: its name, element type and dimensions (`None`: symbolic).
fn value_info(b: &[u8]) -> Result<(String, u64, Vec<Option<usize>>), String> {
    let (mut name, mut elem, mut dims) = (String::new(), 0, vec![]);
    for f in fields(b)? {
        match f {
            (1, Field::Bytes(s)) => name = text(s)?,
            (2, Field::Bytes(ty)) => {
                for t in sub(ty, 1)? {
                    for f in fields(t)? {
                        match f {
                            (1, Field::Varint(v)) => elem = v,
                            (2, Field::Bytes(shape)) => {
                                for dim in sub(shape, 1)? {
                                    let value = fields(dim)?.into_iter().find_map(|f| match f {
                                        (1, Field::Varint(v)) => usize::try_from(v).ok(),
                                        _ => None,
                                    });
                                    dims.push(value);
                                }
                            }
                            _ => {}
                        }
                    }
                }
            }
            _ => {}
        }
    }
    Ok((name, elem, dims))
}

/// The payloads of `b`'s length-delimited fields numbered `want`.
fn sub(b: &[u8], want: u32) -> Result<Vec<&[u8]>, String> {
    let pick = |f| match f {
        (n, Field::Bytes(p)) if n == want => Some(p),
        _ => None,
    };
    Ok(fields(b)?.into_iter().filter_map(pick).collect())
}

/// A protobuf field's payload by wire type (groups are refused).
#[derive(Debug)]
enum Field<'a> {
    Varint(u64),
    /// Skipped: no field the export fills is one.
    Fixed64,
    Bytes(&'a [u8]),
    Fixed32(u32),
}

/// A message's fields in order: `(field number, payload)`.
fn fields(mut b: &[u8]) -> Result<Vec<(u32, Field<'_>)>, String> {
    let mut out = vec![];
    while !b.is_empty() {
        let key = varint(&mut b)?;
        let number = u32::try_from(key >> 3).map_err(|_| "a field number out of range")?;
        let field = match key & 7 {
            0 => Field::Varint(varint(&mut b)?),
            1 => {
                take(&mut b, 8)?;
                Field::Fixed64
            }
            2 => {
                let len = usize::try_from(varint(&mut b)?).map_err(|_| "a length out of range")?;
                Field::Bytes(take(&mut b, len)?)
            }
            5 => Field::Fixed32(u32::from_le_bytes(take(&mut b, 4)?.try_into().expect("4 bytes"))),
            w => return Err(format!("not a protobuf message (wire type {w})")),
        };
        out.push((number, field));
    }
    Ok(out)
}

fn take<'a>(b: &mut &'a [u8], n: usize) -> Result<&'a [u8], String> {
    if b.len() < n {
        return Err("not a protobuf message (it ends inside a field)".into());
    }
    let (head, tail) = b.split_at(n);
    *b = tail;
    Ok(head)
}

fn varint(b: &mut &[u8]) -> Result<u64, String> {
    let mut v = 0u64;
    for shift in (0..64).step_by(7) {
        let byte = *take(b, 1)?.first().expect("one byte");
        v |= u64::from(byte & 0x7f) << shift;
        if byte & 0x80 == 0 {
            return Ok(v);
        }
    }
    Err("not a protobuf message (a varint of more than ten bytes)".into())
}

fn packed_varints(mut p: &[u8]) -> Result<Vec<u64>, String> {
    let mut out = vec![];
    while !p.is_empty() {
        out.push(varint(&mut p)?);
    }
    Ok(out)
}

fn floats_le(p: &[u8]) -> Result<Vec<f32>, String> {
    if p.len() % 4 != 0 {
        return Err("float data whose length is not a multiple of 4".into());
    }
    Ok(p.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes"))).collect())
}

fn text(b: &[u8]) -> Result<String, String> {
    String::from_utf8(b.to_vec()).map_err(|_| "a string that is not UTF-8".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A protobuf field: its key, then the payload.
    fn field(number: u32, wire: u64, payload: &[u8]) -> Vec<u8> {
        let mut out = encode(u64::from(number) << 3 | wire);
        if wire == 2 {
            out.extend(encode(payload.len() as u64));
        }
        out.extend_from_slice(payload);
        out
    }

    fn encode(mut v: u64) -> Vec<u8> {
        let mut out = vec![];
        loop {
            let byte = (v & 0x7f) as u8;
            v >>= 7;
            if v == 0 {
                out.push(byte);
                return out;
            }
            out.push(byte | 0x80);
        }
    }

    fn s(number: u32, text: &str) -> Vec<u8> {
        field(number, 2, text.as_bytes())
    }

    fn init(name: &str, dims: &[u64], values: &[f32]) -> Vec<u8> {
        let mut t: Vec<u8> = dims.iter().flat_map(|&d| field(1, 0, &encode(d))).collect();
        t.extend(field(2, 0, &encode(1)));
        t.extend(s(8, name));
        t.extend(field(9, 2, &values.iter().flat_map(|v| v.to_le_bytes()).collect::<Vec<_>>()));
        field(5, 2, &t)
    }

    fn node(op: &str, inputs: &[&str], out: &str, attrs: &[Vec<u8>]) -> Vec<u8> {
        let mut n: Vec<u8> = inputs.iter().flat_map(|i| s(1, i)).collect();
        n.extend(s(2, out));
        n.extend(s(4, op));
        attrs.iter().for_each(|a| n.extend(field(5, 2, a)));
        field(1, 2, &n)
    }

    fn io(number: u32, name: &str, dims: &[Option<u64>]) -> Vec<u8> {
        let shape: Vec<u8> = dims
            .iter()
            .flat_map(|d| field(1, 2, &d.map_or_else(|| s(2, "batch"), |v| field(1, 0, &encode(v)))))
            .collect();
        let tensor = [field(1, 0, &encode(1)), field(2, 2, &shape)].concat();
        field(number, 2, &[s(1, name), field(2, 2, &field(1, 2, &tensor))].concat())
    }

    /// `y = clip(max(min(W x + b, 1), -1) · 2 - 0.5, 0, 1)` on two observations, three actions.
    fn model(op: &str) -> Vec<u8> {
        let trans_b = [s(1, "transB"), field(3, 0, &encode(1))].concat();
        let graph = [
            node("Gemm", &["obs", "w", "b"], "g", &[trans_b]),
            node(op, &["g"], "t", &[]),
            node("Min", &["t", "one"], "lo", &[]),
            node("Max", &["lo", "minus_one"], "m", &[]),
            node("Mul", &["m", "two"], "x", &[]),
            node("Sub", &["x", "half"], "y", &[]),
            node("Clip", &["y", "", "one"], "action", &[]),
            init("w", &[3, 2], &[1.0, 0.0, 0.0, 1.0, 1.0, -1.0]),
            init("b", &[3], &[0.0, 0.5, 0.0]),
            init("one", &[], &[1.0]),
            init("minus_one", &[], &[-1.0]),
            init("two", &[], &[2.0]),
            init("half", &[1], &[0.5]),
            io(11, "obs", &[None, Some(2)]),
            io(12, "action", &[None, Some(3)]),
        ]
        .concat();
        let meta = field(14, 2, &[s(1, "k"), s(2, "v")].concat());
        [field(1, 0, &encode(8)), field(7, 2, &graph), meta].concat()
    }

    #[test]
    fn a_hand_written_graph_runs_as_its_arithmetic_says() {
        let g = Graph::parse(&model("Relu")).unwrap();
        assert_eq!((g.n_in, g.n_out), (2, 3));
        assert_eq!(g.metadata.get("k").map(String::as_str), Some("v"));
        let relu = |v: f32| v.max(0.0);
        let expect = |x: [f32; 2]| -> Vec<f32> {
            [x[0], x[1] + 0.5, x[0] - x[1]].iter().map(|&v| (relu(v).clamp(-1.0, 1.0) * 2.0 - 0.5).min(1.0)).collect()
        };
        let rows = [[0.3f32, -0.2], [2.0, 0.1], [-1.0, -3.0]];
        let flat: Vec<f32> = rows.concat();
        let out = g.run(&flat, 3).unwrap();
        assert_eq!(out, rows.iter().flat_map(|&r| expect(r)).collect::<Vec<_>>());
        assert!(g.run(&flat[..5], 3).unwrap_err().contains("expected 3 rows of 2"));
    }

    #[test]
    fn what_the_export_does_not_write_is_refused_by_name() {
        let err = Graph::parse(&model("Softplus")).unwrap_err();
        assert!(err.contains("\"Softplus\" is not one vl-gym export writes"), "{err}");
        let bytes = model("Tanh");
        for cut in [1, 7, bytes.len() / 2, bytes.len() - 1] {
            assert!(Graph::parse(&bytes[..cut]).is_err(), "cut at {cut}");
        }
        assert!(Graph::parse(b"not a graph").is_err());
        assert!(Graph::parse(&[]).unwrap_err().contains("no graph"));
    }

    #[test]
    fn gemm_transposes_as_asked() {
        // A (2×3) and B (3×4) as given and stored transposed; C a row broadcast over both rows.
        let a: Vec<f32> = (0..6).map(|v| v as f32 - 2.0).collect();
        let b: Vec<f32> = (0..12).map(|v| (v as f32 * 0.7).sin()).collect();
        let t =
            |d: &[f32], r: usize, c: usize| (0..c).flat_map(|j| (0..r).map(move |i| d[i * c + j])).collect::<Vec<_>>();
        let want: Vec<f32> = (0..2)
            .flat_map(|i| (0..4).map(move |j| (i, j)))
            .map(|(i, j)| 0.5 * (0..3).map(|p| a[i * 3 + p] * b[p * 4 + j]).sum::<f32>() + 2.0 * j as f32)
            .collect();
        let c = Tensor { shape: vec![4], data: vec![0.0, 1.0, 2.0, 3.0] };
        for (ta, tb) in [(false, false), (false, true), (true, false), (true, true)] {
            let at = Tensor {
                shape: if ta { vec![3, 2] } else { vec![2, 3] },
                data: if ta { t(&a, 2, 3) } else { a.clone() },
            };
            let bt = Tensor {
                shape: if tb { vec![4, 3] } else { vec![3, 4] },
                data: if tb { t(&b, 3, 4) } else { b.clone() },
            };
            let y = gemm(&at, &bt, Some(&c), 0.5, 2.0, ta, tb).unwrap();
            assert_eq!(y.shape, [2, 4]);
            y.data.iter().zip(&want).for_each(|(y, w)| assert!((y - w).abs() < 1e-6, "{ta} {tb}: {y} {w}"));
        }
    }

    #[test]
    fn the_station_network_operators_run_as_numpy_does() {
        // obs (rows × 6) as rows × 3 stations × 2, the least over the stations and the most over
        // each station's pair, joined: rows × (2 + 3).
        let ints = |k: &str, v: &[i64]| {
            let packed: Vec<u8> = v.iter().flat_map(|&x| encode(x as u64)).collect();
            [s(1, k), field(8, 2, &packed)].concat()
        };
        let int = |k: &str, v: i64| [s(1, k), field(3, 0, &encode(v as u64))].concat();
        let shape = [field(1, 0, &encode(3)), field(2, 0, &encode(7)), s(8, "shape")].concat();
        let shape =
            [shape, field(7, 2, &[-1i64, 3, 2].iter().flat_map(|&x| encode(x as u64)).collect::<Vec<_>>())].concat();
        let graph = [
            node("Reshape", &["obs", "shape"], "r", &[]),
            node("ReduceMin", &["r"], "lo", &[ints("axes", &[1]), int("keepdims", 0)]),
            node("ReduceMax", &["r"], "hi", &[ints("axes", &[-1]), int("keepdims", 0)]),
            node("Concat", &["lo", "hi"], "action", &[int("axis", 1)]),
            field(5, 2, &shape),
            io(11, "obs", &[None, Some(6)]),
            io(12, "action", &[None, Some(5)]),
        ]
        .concat();
        let g = Graph::parse(&[field(7, 2, &graph)].concat()).unwrap();
        assert_eq!((g.n_in, g.n_out), (6, 5));
        let x = [3.0, -1.0, 0.5, 4.0, -2.0, 7.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0];
        let out = g.run(&x, 2).unwrap();
        assert_eq!(out, [-2.0, -1.0, 3.0, 4.0, 7.0, 1.0, 1.0, 1.0, 1.0, 1.0]);
        let bad = [node("ReduceMin", &["obs"], "action", &[ints("axes", &[0, 1])]), io(11, "obs", &[None, Some(6)])];
        let err =
            Graph::parse(&field(7, 2, &[bad[0].clone(), bad[1].clone(), io(12, "action", &[])].concat())).unwrap_err();
        assert!(err.contains("over one axis"), "{err}");
    }

    #[test]
    fn broadcasting_follows_numpy() {
        let t = |shape: &[usize], data: &[f32]| Tensor { shape: shape.to_vec(), data: data.to_vec() };
        let col = t(&[2, 1], &[10.0, 20.0]);
        let row = t(&[3], &[1.0, 2.0, 3.0]);
        assert_eq!(broadcast(&col, &row, |a, b| a + b).unwrap(), t(&[2, 3], &[11.0, 12.0, 13.0, 21.0, 22.0, 23.0]));
        assert!(broadcast(&t(&[2], &[0.0; 2]), &row, |a, b| a + b).is_err());
    }
}
