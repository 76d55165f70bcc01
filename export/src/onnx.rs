//! The subset of the ONNX protobuf schema that the exporter writes, as hand-written `prost`
//! messages, plus a small builder for graphs.
//!
//! Field numbers follow `onnx/onnx.proto` (IR version 8 and later); only the messages and
//! fields we emit are declared, and a decoder skips any other field, so models written by other
//! tools still decode (minus what we leave out). Names match the schema so the spec reads
//! across: `ModelProto::graph`, `NodeProto::op_type`, `TensorProto::raw_data`, ...
//!
//! Why hand-written instead of `prost-build`: no `protoc` and no vendored `.proto` in the tree,
//! and the subset is small and stable.
//!
//! ```text
//! ModelProto ── opset_import: [OperatorSetIdProto]
//!   └─ graph: GraphProto ── input/output: [ValueInfoProto] ── TypeProto::Tensor
//!        ├─ initializer: [TensorProto]                         └─ TensorShapeProto
//!        └─ node: [NodeProto] ── attribute: [AttributeProto]
//! ```

pub use prost::Message;

/// IR version written by [`model`]. IR 8 is what ONNX 1.10–1.13 wrote for opsets 15–18, and
/// every ONNX Runtime we target reads it.
pub const IR_VERSION: i64 = 8;

/// Default ONNX operator set (domain `""`) for [`model`].
pub const DEFAULT_OPSET: i64 = 17;

/// `producer_name` written by [`model`].
pub const PRODUCER_NAME: &str = "rocket-export";

#[derive(Clone, PartialEq, Message)]
pub struct ModelProto {
    #[prost(int64, tag = "1")]
    pub ir_version: i64,
    #[prost(message, repeated, tag = "8")]
    pub opset_import: Vec<OperatorSetIdProto>,
    #[prost(string, tag = "2")]
    pub producer_name: String,
    #[prost(string, tag = "3")]
    pub producer_version: String,
    #[prost(string, tag = "4")]
    pub domain: String,
    #[prost(int64, tag = "5")]
    pub model_version: i64,
    #[prost(string, tag = "6")]
    pub doc_string: String,
    #[prost(message, optional, tag = "7")]
    pub graph: Option<GraphProto>,
    #[prost(message, repeated, tag = "14")]
    pub metadata_props: Vec<StringStringEntryProto>,
}

#[derive(Clone, PartialEq, Message)]
pub struct OperatorSetIdProto {
    /// `""` is the default ONNX domain (`ai.onnx`).
    #[prost(string, tag = "1")]
    pub domain: String,
    #[prost(int64, tag = "2")]
    pub version: i64,
}

#[derive(Clone, PartialEq, Message)]
pub struct StringStringEntryProto {
    #[prost(string, tag = "1")]
    pub key: String,
    #[prost(string, tag = "2")]
    pub value: String,
}

#[derive(Clone, PartialEq, Message)]
pub struct GraphProto {
    /// Sorted topologically.
    #[prost(message, repeated, tag = "1")]
    pub node: Vec<NodeProto>,
    #[prost(string, tag = "2")]
    pub name: String,
    #[prost(message, repeated, tag = "5")]
    pub initializer: Vec<TensorProto>,
    #[prost(string, tag = "10")]
    pub doc_string: String,
    #[prost(message, repeated, tag = "11")]
    pub input: Vec<ValueInfoProto>,
    #[prost(message, repeated, tag = "12")]
    pub output: Vec<ValueInfoProto>,
    #[prost(message, repeated, tag = "13")]
    pub value_info: Vec<ValueInfoProto>,
    #[prost(message, repeated, tag = "16")]
    pub metadata_props: Vec<StringStringEntryProto>,
}

#[derive(Clone, PartialEq, Message)]
pub struct NodeProto {
    #[prost(string, repeated, tag = "1")]
    pub input: Vec<String>,
    #[prost(string, repeated, tag = "2")]
    pub output: Vec<String>,
    #[prost(string, tag = "3")]
    pub name: String,
    #[prost(string, tag = "4")]
    pub op_type: String,
    #[prost(string, tag = "7")]
    pub domain: String,
    #[prost(message, repeated, tag = "5")]
    pub attribute: Vec<AttributeProto>,
    #[prost(string, tag = "6")]
    pub doc_string: String,
    #[prost(message, repeated, tag = "9")]
    pub metadata_props: Vec<StringStringEntryProto>,
}

/// One named attribute. `r#type` says which value field is set. The scalar fields keep their
/// presence (`Option`), as in the proto2 schema, so an attribute equal to 0 is still written.
#[derive(Clone, PartialEq, Message)]
pub struct AttributeProto {
    #[prost(string, tag = "1")]
    pub name: String,
    #[prost(string, tag = "21")]
    pub ref_attr_name: String,
    #[prost(string, tag = "13")]
    pub doc_string: String,
    #[prost(enumeration = "attribute_proto::AttributeType", tag = "20")]
    pub r#type: i32,
    #[prost(float, optional, tag = "2")]
    pub f: Option<f32>,
    #[prost(int64, optional, tag = "3")]
    pub i: Option<i64>,
    #[prost(bytes = "vec", optional, tag = "4")]
    pub s: Option<Vec<u8>>,
    #[prost(message, optional, tag = "5")]
    pub t: Option<TensorProto>,
    #[prost(message, optional, boxed, tag = "6")]
    pub g: Option<Box<GraphProto>>,
    #[prost(float, repeated, tag = "7")]
    pub floats: Vec<f32>,
    #[prost(int64, repeated, tag = "8")]
    pub ints: Vec<i64>,
    #[prost(bytes = "vec", repeated, tag = "9")]
    pub strings: Vec<Vec<u8>>,
    #[prost(message, repeated, tag = "10")]
    pub tensors: Vec<TensorProto>,
    #[prost(message, repeated, tag = "11")]
    pub graphs: Vec<GraphProto>,
}

pub mod attribute_proto {
    #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, prost::Enumeration)]
    #[repr(i32)]
    pub enum AttributeType {
        Undefined = 0,
        Float = 1,
        Int = 2,
        String = 3,
        Tensor = 4,
        Graph = 5,
        SparseTensor = 11,
        TypeProto = 13,
        Floats = 6,
        Ints = 7,
        Strings = 8,
        Tensors = 9,
        Graphs = 10,
        SparseTensors = 12,
        TypeProtos = 14,
    }
}

#[derive(Clone, PartialEq, Message)]
pub struct ValueInfoProto {
    #[prost(string, tag = "1")]
    pub name: String,
    #[prost(message, optional, tag = "2")]
    pub r#type: Option<TypeProto>,
    #[prost(string, tag = "3")]
    pub doc_string: String,
    #[prost(message, repeated, tag = "4")]
    pub metadata_props: Vec<StringStringEntryProto>,
}

/// Only the tensor case of the schema's `oneof value` (no sequences, maps or optionals).
#[derive(Clone, PartialEq, Message)]
pub struct TypeProto {
    #[prost(oneof = "type_proto::Value", tags = "1")]
    pub value: Option<type_proto::Value>,
    #[prost(string, tag = "6")]
    pub denotation: String,
}

pub mod type_proto {
    #[derive(Clone, PartialEq, prost::Oneof)]
    pub enum Value {
        #[prost(message, tag = "1")]
        TensorType(Tensor),
    }

    #[derive(Clone, PartialEq, prost::Message)]
    pub struct Tensor {
        /// A `tensor_proto::DataType`.
        #[prost(int32, tag = "1")]
        pub elem_type: i32,
        /// Absent means "any rank"; present with no `dim` means a scalar.
        #[prost(message, optional, tag = "2")]
        pub shape: Option<super::TensorShapeProto>,
    }
}

#[derive(Clone, PartialEq, Message)]
pub struct TensorShapeProto {
    #[prost(message, repeated, tag = "1")]
    pub dim: Vec<tensor_shape_proto::Dimension>,
}

pub mod tensor_shape_proto {
    #[derive(Clone, PartialEq, prost::Message)]
    pub struct Dimension {
        /// A oneof, so `DimValue(0)` is written, unlike a plain proto3 zero.
        #[prost(oneof = "dimension::Value", tags = "1, 2")]
        pub value: Option<dimension::Value>,
        #[prost(string, tag = "3")]
        pub denotation: String,
    }

    pub mod dimension {
        #[derive(Clone, PartialEq, prost::Oneof)]
        pub enum Value {
            #[prost(int64, tag = "1")]
            DimValue(i64),
            /// A symbolic size such as `"batch"`.
            #[prost(string, tag = "2")]
            DimParam(String),
        }
    }
}

/// A serialized tensor. We write `raw_data` (fixed-width little-endian, row-major); the typed
/// `*_data` fields are declared so that models from other tools decode too.
#[derive(Clone, PartialEq, Message)]
pub struct TensorProto {
    #[prost(int64, repeated, tag = "1")]
    pub dims: Vec<i64>,
    /// A `tensor_proto::DataType`.
    #[prost(int32, tag = "2")]
    pub data_type: i32,
    #[prost(float, repeated, tag = "4")]
    pub float_data: Vec<f32>,
    #[prost(int32, repeated, tag = "5")]
    pub int32_data: Vec<i32>,
    #[prost(bytes = "vec", repeated, tag = "6")]
    pub string_data: Vec<Vec<u8>>,
    #[prost(int64, repeated, tag = "7")]
    pub int64_data: Vec<i64>,
    #[prost(string, tag = "8")]
    pub name: String,
    #[prost(string, tag = "12")]
    pub doc_string: String,
    #[prost(bytes = "vec", tag = "9")]
    pub raw_data: Vec<u8>,
    #[prost(double, repeated, tag = "10")]
    pub double_data: Vec<f64>,
    #[prost(uint64, repeated, tag = "11")]
    pub uint64_data: Vec<u64>,
}

pub mod tensor_proto {
    /// Element types (the common ones; the schema has more, e.g. float8 and int4).
    #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, prost::Enumeration)]
    #[repr(i32)]
    pub enum DataType {
        Undefined = 0,
        Float = 1,
        Uint8 = 2,
        Int8 = 3,
        Uint16 = 4,
        Int16 = 5,
        Int32 = 6,
        Int64 = 7,
        String = 8,
        Bool = 9,
        Float16 = 10,
        Double = 11,
        Uint32 = 12,
        Uint64 = 13,
        Complex64 = 14,
        Complex128 = 15,
        Bfloat16 = 16,
    }
}

pub use tensor_proto::DataType;

// ---------------------------------------------------------------------------------------------
// Builders

/// One dimension of a graph input or output.
#[derive(Clone, Debug, PartialEq)]
pub enum Dim {
    Fixed(i64),
    /// A symbolic size, e.g. `"batch"`; equal names mean equal sizes.
    Named(String),
}

impl From<i64> for Dim {
    fn from(n: i64) -> Self {
        Dim::Fixed(n)
    }
}

impl From<&str> for Dim {
    fn from(name: &str) -> Self {
        Dim::Named(name.to_owned())
    }
}

impl ValueInfoProto {
    /// A tensor value of element type `elem` and shape `dims`.
    pub fn tensor(name: impl Into<String>, elem: DataType, dims: &[Dim]) -> Self {
        use tensor_shape_proto::{dimension::Value as D, Dimension};
        let dim = dims
            .iter()
            .map(|d| Dimension {
                value: Some(match d {
                    Dim::Fixed(n) => D::DimValue(*n),
                    Dim::Named(s) => D::DimParam(s.clone()),
                }),
                denotation: String::new(),
            })
            .collect();
        ValueInfoProto {
            name: name.into(),
            r#type: Some(TypeProto {
                value: Some(type_proto::Value::TensorType(type_proto::Tensor {
                    elem_type: elem as i32,
                    shape: Some(TensorShapeProto { dim }),
                })),
                denotation: String::new(),
            }),
            ..Default::default()
        }
    }
}

impl TensorProto {
    /// A float tensor of shape `dims` (row-major `data`), stored in `raw_data`.
    ///
    /// Panics if `data.len()` is not the product of `dims`: a shape bug in the exporter, not
    /// an input error.
    pub fn from_f32(name: impl Into<String>, dims: &[i64], data: &[f32]) -> Self {
        let raw = data.iter().flat_map(|x| x.to_le_bytes()).collect();
        Self::raw(name.into(), dims, DataType::Float, data.len(), raw)
    }

    /// An int64 tensor (shapes, axes, indices), stored in `raw_data`. Panics like
    /// [`TensorProto::from_f32`].
    /// A tensor of any element type from its little-endian bytes (`bytes.len()` must equal
    /// the element count times the element size).
    pub fn from_raw(
        name: impl Into<String>,
        dims: &[i64],
        ty: DataType,
        elem_size: usize,
        raw_data: Vec<u8>,
    ) -> Self {
        assert_eq!(raw_data.len() % elem_size, 0);
        let numel = raw_data.len() / elem_size;
        Self::raw(name.into(), dims, ty, numel, raw_data)
    }

    pub fn from_i64(name: impl Into<String>, dims: &[i64], data: &[i64]) -> Self {
        let raw = data.iter().flat_map(|x| x.to_le_bytes()).collect();
        Self::raw(name.into(), dims, DataType::Int64, data.len(), raw)
    }

    fn raw(name: String, dims: &[i64], ty: DataType, numel: usize, raw_data: Vec<u8>) -> Self {
        let want: i64 = dims.iter().product();
        assert_eq!(
            want as usize, numel,
            "tensor data does not match dims {dims:?}"
        );
        TensorProto {
            dims: dims.to_vec(),
            data_type: ty as i32,
            name,
            raw_data,
            ..Default::default()
        }
    }
}

impl AttributeProto {
    fn named(name: &str, ty: attribute_proto::AttributeType) -> Self {
        AttributeProto {
            name: name.to_owned(),
            r#type: ty as i32,
            ..Default::default()
        }
    }

    pub fn float(name: &str, v: f32) -> Self {
        AttributeProto {
            f: Some(v),
            ..Self::named(name, attribute_proto::AttributeType::Float)
        }
    }

    pub fn int(name: &str, v: i64) -> Self {
        AttributeProto {
            i: Some(v),
            ..Self::named(name, attribute_proto::AttributeType::Int)
        }
    }

    pub fn string(name: &str, v: &str) -> Self {
        let s = Some(v.as_bytes().to_vec());
        AttributeProto {
            s,
            ..Self::named(name, attribute_proto::AttributeType::String)
        }
    }

    pub fn tensor(name: &str, t: TensorProto) -> Self {
        AttributeProto {
            t: Some(t),
            ..Self::named(name, attribute_proto::AttributeType::Tensor)
        }
    }

    pub fn floats(name: &str, v: &[f32]) -> Self {
        let floats = v.to_vec();
        AttributeProto {
            floats,
            ..Self::named(name, attribute_proto::AttributeType::Floats)
        }
    }

    pub fn ints(name: &str, v: &[i64]) -> Self {
        AttributeProto {
            ints: v.to_vec(),
            ..Self::named(name, attribute_proto::AttributeType::Ints)
        }
    }
}

impl NodeProto {
    /// A node of the default domain computing `outputs = op_type(inputs)`.
    pub fn new(op_type: &str, inputs: &[&str], outputs: &[&str]) -> Self {
        NodeProto {
            input: inputs.iter().map(|s| s.to_string()).collect(),
            output: outputs.iter().map(|s| s.to_string()).collect(),
            op_type: op_type.to_owned(),
            ..Default::default()
        }
    }

    pub fn with_name(mut self, name: impl Into<String>) -> Self {
        self.name = name.into();
        self
    }

    pub fn with_attr(mut self, attr: AttributeProto) -> Self {
        self.attribute.push(attr);
        self
    }
}

/// Collects a graph in the order a reader expects: inputs, initializers, nodes (topological,
/// i.e. the order they are added), outputs.
#[derive(Clone, Debug, Default)]
pub struct GraphBuilder {
    graph: GraphProto,
}

impl GraphBuilder {
    pub fn new(name: impl Into<String>) -> Self {
        GraphBuilder {
            graph: GraphProto {
                name: name.into(),
                ..Default::default()
            },
        }
    }

    pub fn input(mut self, name: &str, elem: DataType, dims: &[Dim]) -> Self {
        self.graph
            .input
            .push(ValueInfoProto::tensor(name, elem, dims));
        self
    }

    pub fn output(mut self, name: &str, elem: DataType, dims: &[Dim]) -> Self {
        self.graph
            .output
            .push(ValueInfoProto::tensor(name, elem, dims));
        self
    }

    pub fn initializer(mut self, tensor: TensorProto) -> Self {
        self.graph.initializer.push(tensor);
        self
    }

    pub fn node(mut self, node: NodeProto) -> Self {
        self.graph.node.push(node);
        self
    }

    pub fn build(self) -> GraphProto {
        self.graph
    }
}

/// Wraps `graph` into a model importing the default ONNX domain at `opset`.
pub fn model(graph: GraphProto, opset: i64) -> ModelProto {
    ModelProto {
        ir_version: IR_VERSION,
        opset_import: vec![OperatorSetIdProto {
            domain: String::new(),
            version: opset,
        }],
        producer_name: PRODUCER_NAME.to_owned(),
        producer_version: env!("CARGO_PKG_VERSION").to_owned(),
        graph: Some(graph),
        ..Default::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A model touching every message type and most field kinds.
    fn sample_model() -> ModelProto {
        let sub = GraphBuilder::new("branch")
            .output("z", DataType::Float, &[])
            .node(NodeProto::new("Identity", &["w"], &["z"]))
            .build();
        let graph = GraphBuilder::new("sample")
            .input("x", DataType::Float, &["batch".into(), 3.into()])
            .output("y", DataType::Float, &["batch".into(), 2.into()])
            .initializer(TensorProto::from_f32(
                "w",
                &[3, 2],
                &[1.0, -2.0, 0.5, 0.0, 3.25, -1.0],
            ))
            .initializer(TensorProto::from_i64("shape", &[2], &[-1, 2]))
            .node(
                NodeProto::new("MatMul", &["x", "w"], &["y"])
                    .with_name("fc")
                    .with_attr(AttributeProto::float("alpha", 0.0))
                    .with_attr(AttributeProto::int("axis", 0))
                    .with_attr(AttributeProto::string("mode", "linear"))
                    .with_attr(AttributeProto::ints("perm", &[1, 0]))
                    .with_attr(AttributeProto::floats("scales", &[0.5, 2.0]))
                    .with_attr(AttributeProto::tensor(
                        "value",
                        TensorProto::from_f32("", &[], &[7.0]),
                    ))
                    .with_attr(AttributeProto {
                        g: Some(Box::new(sub)),
                        ..AttributeProto::named(
                            "then_branch",
                            attribute_proto::AttributeType::Graph,
                        )
                    }),
            )
            .build();
        let mut m = model(graph, DEFAULT_OPSET);
        m.metadata_props.push(StringStringEntryProto {
            key: "k".into(),
            value: "v".into(),
        });
        m
    }

    #[test]
    fn model_round_trips_through_bytes() {
        let m = sample_model();
        let bytes = m.encode_to_vec();
        let back = ModelProto::decode(bytes.as_slice()).unwrap();
        assert_eq!(back, m);
        assert_eq!(back.encode_to_vec(), bytes);
    }

    /// Golden bytes guard the field numbers and the presence rules that ONNX readers rely on.
    #[test]
    fn golden_bytes_of_small_messages() {
        let opset = OperatorSetIdProto {
            domain: String::new(),
            version: 17,
        };
        assert_eq!(opset.encode_to_vec(), [0x10, 17]); // field 2, varint
                                                       // A zero-sized dimension is still written (oneof), as is a zero attribute (optional).
        let dim = ValueInfoProto::tensor("", DataType::Float, &[Dim::Fixed(0)]);
        let shape = [0x12, 0x04, 0x0a, 0x02, 0x08, 0x00]; // shape { dim { dim_value: 0 } }
        let tensor = [&[0x08, 0x01][..], &shape].concat(); // elem_type: FLOAT, shape
        let ty = [&[0x0a, tensor.len() as u8][..], &tensor].concat(); // tensor_type
        assert_eq!(
            dim.encode_to_vec(),
            [&[0x12, ty.len() as u8][..], &ty].concat()
        );
        let attr = AttributeProto::int("a", 0);
        // name "a" (1), i: 0 (3), type: INT (20 -> key 0xa0 0x01).
        assert_eq!(
            attr.encode_to_vec(),
            [0x0a, 0x01, b'a', 0x18, 0x00, 0xa0, 0x01, 0x02]
        );
        let t = TensorProto::from_f32("t", &[1], &[1.0]);
        // dims (1, packed), data_type (2), name (8), raw_data (9).
        let want = [
            0x0a, 0x01, 0x01, 0x10, 0x01, 0x42, 0x01, b't', 0x4a, 0x04, 0, 0, 0x80, 0x3f,
        ];
        assert_eq!(t.encode_to_vec(), want);
    }

    #[test]
    #[should_panic(expected = "does not match dims")]
    fn tensor_with_wrong_length_panics() {
        TensorProto::from_f32("w", &[2, 2], &[1.0, 2.0, 3.0]);
    }
}
