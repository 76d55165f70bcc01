//! A small emitter for ONNX graphs: names values, adds initializers once (named by their
//! checkpoint key), and provides the composite layers the policy needs. Weight precision is
//! decided here, in one place:
//!
//! * `F32`: initializers as float32.
//! * `F16`: every initializer stored as float16 and `Cast` to float32 on load (half the file
//!   size; compute stays float32, which the CPU kernels want).
//! * `Int8`: the weights of every matrix product (linear layers; not convolutions, embeddings,
//!   norms) stored as int8 with per-output-channel symmetric scales and run with
//!   `com.microsoft.DynamicQuantizeMatMul` (activations quantized per tensor at run time);
//!   everything else float32.

use crate::onnx::{
    AttributeProto, DataType, Dim, GraphBuilder, ModelProto, NodeProto, OperatorSetIdProto,
    TensorProto, ValueInfoProto,
};
use std::collections::{BTreeMap, HashSet};

/// Weight storage precision of an export.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    F32,
    F16,
    Int8,
}

impl std::str::FromStr for Precision {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "f32" => Ok(Self::F32),
            "f16" => Ok(Self::F16),
            "int8" => Ok(Self::Int8),
            _ => Err(format!("precision `{s}`: expected f32, f16 or int8")),
        }
    }
}

/// Named float32 tensors (a state dict), shape + row-major data.
#[derive(Debug, Default, Clone)]
pub struct Weights {
    pub tensors: BTreeMap<String, (Vec<usize>, Vec<f32>)>,
}

impl Weights {
    pub fn get(&self, key: &str) -> &(Vec<usize>, Vec<f32>) {
        self.tensors
            .get(key)
            .unwrap_or_else(|| panic!("weight `{key}` missing (checked before export)"))
    }
}

/// Graph under construction.
/// Whether a linear module has a bias.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bias {
    Yes,
    No,
}

/// A checkpoint key prefix, built the way candle's `VarBuilder::pp` builds one: a module
/// function takes the prefix of its module and derives its children with [`Prefix::pp`], so
/// initializer names follow the reference module tree instead of being spelled with `format!`.
///
/// ```
/// # use export::graph::Prefix;
/// let block = Prefix::new("recurrent").pp("blocks").pp(2);
/// assert_eq!(block.pp("r").pp("orc_block").key("b_nd"), "recurrent.blocks.2.r.orc_block.b_nd");
/// assert_eq!(Prefix::root().key("final_ln"), "final_ln");
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Prefix(String);

impl Prefix {
    /// The checkpoint root (no prefix).
    pub fn root() -> Self {
        Prefix(String::new())
    }

    pub fn new(module: &str) -> Self {
        Prefix::root().pp(module)
    }

    /// The child module `name` (a field name or a list index).
    pub fn pp(&self, name: impl std::fmt::Display) -> Self {
        Prefix(self.key(&name.to_string()))
    }

    /// The full key of `leaf` (a parameter or buffer) in this module.
    pub fn key(&self, leaf: &str) -> String {
        if self.0.is_empty() {
            leaf.to_string()
        } else {
            format!("{}.{leaf}", self.0)
        }
    }

    pub fn as_str(&self) -> &str {
        &self.0
    }
}

pub struct Emitter<'w> {
    pub nodes: Vec<NodeProto>,
    pub initializers: Vec<TensorProto>,
    pub inputs: Vec<ValueInfoProto>,
    pub outputs: Vec<ValueInfoProto>,
    weights: &'w Weights,
    precision: Precision,
    added: HashSet<String>,
    loaded: BTreeMap<String, String>,
    counter: usize,
    pub uses_ms_domain: bool,
}

fn f16_bits(x: f32) -> u16 {
    half::f16::from_f32(x).to_bits()
}

impl<'w> Emitter<'w> {
    pub fn new(weights: &'w Weights, precision: Precision) -> Self {
        Self {
            nodes: Vec::new(),
            initializers: Vec::new(),
            inputs: Vec::new(),
            outputs: Vec::new(),
            weights,
            precision,
            added: HashSet::new(),
            loaded: BTreeMap::new(),
            counter: 0,
            uses_ms_domain: false,
        }
    }

    /// The finished model: this emitter's nodes, initializers and I/O as graph `name`, at the
    /// default opset, plus `com.microsoft` v1 when an int8 layer used it.
    pub fn into_model(self, name: &str) -> ModelProto {
        let ms = self.uses_ms_domain;
        let mut graph = GraphBuilder::new(name).build();
        graph.node = self.nodes;
        graph.initializer = self.initializers;
        graph.input = self.inputs;
        graph.output = self.outputs;
        let mut m = crate::onnx::model(graph, crate::onnx::DEFAULT_OPSET);
        if ms {
            m.opset_import.push(OperatorSetIdProto {
                domain: "com.microsoft".into(),
                version: 1,
            });
        }
        m
    }

    /// The precision this emitter writes linear layers at.
    pub fn precision(&self) -> Precision {
        self.precision
    }

    pub fn input(&mut self, name: &str, ty: DataType, dims: &[i64]) -> String {
        let dims: Vec<Dim> = dims.iter().map(|&d| Dim::Fixed(d)).collect();
        self.inputs.push(ValueInfoProto::tensor(name, ty, &dims));
        name.to_string()
    }

    /// Expose `value` as the graph output `name`.
    pub fn output(&mut self, value: &str, name: &str, ty: DataType, dims: &[i64]) {
        self.nodes
            .push(NodeProto::new("Identity", &[value], &[name]));
        let dims: Vec<Dim> = dims.iter().map(|&d| Dim::Fixed(d)).collect();
        self.outputs.push(ValueInfoProto::tensor(name, ty, &dims));
    }

    fn fresh(&mut self, hint: &str) -> String {
        self.counter += 1;
        format!("{hint}_{}", self.counter)
    }

    /// One node with one output.
    pub fn op(&mut self, op: &str, inputs: &[&str], attrs: Vec<AttributeProto>) -> String {
        let out = self.fresh(&op.to_lowercase());
        let mut node = NodeProto::new(op, inputs, &[&out]).with_name(out.clone());
        node.attribute = attrs;
        self.nodes.push(node);
        out
    }

    pub fn const_i64(&mut self, hint: &str, dims: &[i64], data: &[i64]) -> String {
        let name = self.fresh(hint);
        self.initializers
            .push(TensorProto::from_i64(name.clone(), dims, data));
        name
    }

    pub fn const_f32(&mut self, hint: &str, dims: &[i64], data: &[f32]) -> String {
        let name = self.fresh(hint);
        self.initializers
            .push(TensorProto::from_f32(name.clone(), dims, data));
        name
    }

    pub fn const_bool(&mut self, hint: &str, dims: &[i64], data: &[bool]) -> String {
        let name = self.fresh(hint);
        let raw = data.iter().map(|&b| b as u8).collect();
        self.initializers.push(TensorProto::from_raw(
            name.clone(),
            dims,
            DataType::Bool,
            1,
            raw,
        ));
        name
    }

    /// A float weight by checkpoint key, as a float32 value (Cast from f16 in F16 mode).
    pub fn weight(&mut self, key: &str) -> String {
        if let Some(v) = self.loaded.get(key) {
            return v.clone();
        }
        let (shape, data) = self.weights.get(key);
        let dims: Vec<i64> = shape.iter().map(|&d| d as i64).collect();
        let value = if self.precision == Precision::F16 {
            let raw = data
                .iter()
                .flat_map(|&x| f16_bits(x).to_le_bytes())
                .collect();
            self.initializers
                .push(TensorProto::from_raw(key, &dims, DataType::Float16, 2, raw));
            self.op(
                "Cast",
                &[key],
                vec![AttributeProto::int("to", DataType::Float as i64)],
            )
        } else {
            self.initializers
                .push(TensorProto::from_f32(key, &dims, data));
            key.to_string()
        };
        self.added.insert(key.to_string());
        self.loaded.insert(key.to_string(), value.clone());
        value
    }

    /// `x · Wᵀ (+ b)` for a PyTorch linear weight `w_key` of shape (out, in).
    pub fn linear(&mut self, x: &str, w_key: &str, b_key: Option<&str>) -> String {
        if self.precision == Precision::Int8 {
            // The bias rides in DynamicQuantizeMatMul's output stage (input 4), not a separate
            // pass over the output.
            let b = b_key.map(|b| self.weight(b));
            return self.int8_matmul(x, w_key, b.as_deref());
        }
        let w = self.weight(w_key);
        let wt = self.op(
            "Transpose",
            &[&w],
            vec![AttributeProto::ints("perm", &[1, 0])],
        );
        let y = self.op("MatMul", &[x, &wt], vec![]);
        match b_key {
            Some(b) => {
                let b = self.weight(b);
                self.op("Add", &[&y, &b], vec![])
            }
            None => y,
        }
    }

    /// A PyTorch `nn.Linear` module: `weight` (out, in), and `bias` when it has one.
    pub fn linear_module(&mut self, x: &str, module: &Prefix, bias: Bias) -> String {
        let b = match bias {
            Bias::Yes => Some(module.key("bias")),
            Bias::No => None,
        };
        self.linear(x, &module.key("weight"), b.as_deref())
    }

    /// Per-output-channel symmetric int8 weights + DynamicQuantizeMatMul, `+ bias` in its
    /// output stage when given.
    fn int8_matmul(&mut self, x: &str, w_key: &str, bias: Option<&str>) -> String {
        let (shape, data) = self.weights.get(w_key);
        let (out, inp) = (shape[0], shape[1]);
        let mut q = vec![0i8; out * inp];
        let mut scales = vec![0f32; out];
        for o in 0..out {
            let row = &data[o * inp..(o + 1) * inp];
            let amax = row.iter().fold(0f32, |m, v| m.max(v.abs()));
            let s = if amax > 0.0 { amax / 127.0 } else { 1.0 };
            scales[o] = s;
            for i in 0..inp {
                // Stored transposed: B is (in, out) for A·B.
                q[i * out + o] = (row[i] / s).round().clamp(-127.0, 127.0) as i8;
            }
        }
        let raw = q.iter().map(|&v| v as u8).collect();
        self.initializers.push(TensorProto::from_raw(
            w_key,
            &[inp as i64, out as i64],
            DataType::Int8,
            1,
            raw,
        ));
        self.added.insert(w_key.to_string());
        let s = format!("{w_key}.scale");
        self.initializers
            .push(TensorProto::from_f32(s.clone(), &[out as i64], &scales));
        self.uses_ms_domain = true;
        let outname = self.fresh("dqmatmul");
        // Symmetric weights: no zero point (an absent input is zero, and MLAS then skips the
        // per-column zero-point correction).
        let inputs: Vec<&str> = match bias {
            Some(b) => vec![x, w_key, &s, "", b],
            None => vec![x, w_key, &s],
        };
        let mut node = NodeProto::new("DynamicQuantizeMatMul", &inputs, &[&outname])
            .with_name(outname.clone());
        node.domain = "com.microsoft".into();
        self.nodes.push(node);
        outname
    }

    /// LayerNormalization over the last axis, with the module's `weight` and `bias`.
    pub fn layer_norm(&mut self, x: &str, module: &Prefix, eps: f32) -> String {
        let w = self.weight(&module.key("weight"));
        let b = self.weight(&module.key("bias"));
        self.op(
            "LayerNormalization",
            &[x, &w, &b],
            vec![
                AttributeProto::int("axis", -1),
                AttributeProto::float("epsilon", eps),
            ],
        )
    }

    /// Exact (erf) GELU, `(x · ½) · (1 + erf(x / √2))`: standard ONNX ops written in the
    /// order ONNX Runtime's `GeluFusion` matches (Div by √2 → Erf → Add 1, times `Mul(x, ½)`),
    /// so it runs as one fused `Gelu` kernel instead of five passes over the activations.
    pub fn gelu(&mut self, x: &str) -> String {
        let sqrt2 = self.const_f32("sqrt2", &[], &[std::f32::consts::SQRT_2]);
        let half = self.const_f32("half", &[], &[0.5]);
        let one = self.const_f32("one", &[], &[1.0]);
        let a = self.op("Div", &[x, &sqrt2], vec![]);
        let e = self.op("Erf", &[&a], vec![]);
        let e1 = self.op("Add", &[&e, &one], vec![]);
        let h = self.op("Mul", &[x, &half], vec![]);
        self.op("Mul", &[&h, &e1], vec![])
    }

    pub fn reshape(&mut self, x: &str, shape: &[i64]) -> String {
        let s = self.const_i64("shape", &[shape.len() as i64], shape);
        self.op("Reshape", &[x, &s], vec![])
    }

    pub fn transpose(&mut self, x: &str, perm: &[i64]) -> String {
        self.op("Transpose", &[x], vec![AttributeProto::ints("perm", perm)])
    }

    /// `x[start:end]` along `axis`.
    pub fn slice(&mut self, x: &str, axis: i64, start: i64, end: i64) -> String {
        let s = self.const_i64("start", &[1], &[start]);
        let e = self.const_i64("end", &[1], &[end]);
        let a = self.const_i64("axis", &[1], &[axis]);
        self.op("Slice", &[x, &s, &e, &a], vec![])
    }

    /// `x[..., i, ...]` along `axis` (rank drops by one).
    pub fn select(&mut self, x: &str, axis: i64, i: i64) -> String {
        let idx = self.const_i64("idx", &[], &[i]);
        self.op(
            "Gather",
            &[x, &idx],
            vec![AttributeProto::int("axis", axis)],
        )
    }

    pub fn concat(&mut self, xs: &[&str], axis: i64) -> String {
        self.op("Concat", xs, vec![AttributeProto::int("axis", axis)])
    }

    /// Multi-head self-attention core on fused qkv (B, N, 3D) with contiguous heads, scale
    /// 1/√hd: returns (B, N, D) before the output projection.
    pub fn mhsa_fused(&mut self, qkv: &str, n: i64, d: i64, heads: i64) -> String {
        self.mhsa_fused_rows(qkv, n, d, heads, n)
    }

    /// [`Emitter::mhsa_fused`] for the first `rows` queries only, against the keys and values
    /// of all `n` tokens → (1, rows, D): each output row is the same computation as the full
    /// attention's row, so a layer whose later rows are discarded need not compute them.
    pub fn mhsa_fused_rows(&mut self, qkv: &str, n: i64, d: i64, heads: i64, rows: i64) -> String {
        let hd = d / heads;
        let r = self.reshape(qkv, &[1, n, 3, heads, hd]);
        let p = self.transpose(&r, &[2, 0, 3, 1, 4]); // (3, 1, heads, N, hd)
        let q = self.select(&p, 0, 0);
        let q = if rows < n {
            self.slice(&q, 2, 0, rows)
        } else {
            q
        };
        let k = self.select(&p, 0, 1);
        let v = self.select(&p, 0, 2);
        let kt = self.transpose(&k, &[0, 1, 3, 2]);
        let logits = self.op("MatMul", &[&q, &kt], vec![]);
        let scale = self.const_f32("scale", &[], &[1.0 / (hd as f32).sqrt()]);
        let logits = self.op("Mul", &[&logits, &scale], vec![]);
        let attn = self.op("Softmax", &[&logits], vec![AttributeProto::int("axis", -1)]);
        let a = self.op("MatMul", &[&attn, &v], vec![]);
        let a = self.transpose(&a, &[0, 2, 1, 3]);
        self.reshape(&a, &[1, rows, d])
    }

    /// Keys of all checkpoint weights the graph references.
    pub fn weight_keys(&self) -> Vec<String> {
        let mut v: Vec<String> = self.added.iter().cloned().collect();
        v.sort();
        v
    }
}
