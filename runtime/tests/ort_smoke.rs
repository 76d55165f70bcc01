//! Smoke tests that ONNX Runtime loads and runs a model written with `export::onnx`:
//! `Y = MatMul(X, W) + B` against the same sum computed here.

use export::onnx::{model, DataType, Dim, GraphBuilder, Message, NodeProto, TensorProto};
use ort::value::Tensor;
use runtime::{session_from_memory, OrtError};

const W: [[f32; 2]; 3] = [[1.0, -2.0], [0.5, 0.25], [-1.5, 3.0]]; // [3, 2]
const B: [f32; 2] = [0.1, -0.2]; // [2]

fn affine_model() -> Vec<u8> {
    let batch = || Dim::from("batch");
    let graph = GraphBuilder::new("affine")
        .input("X", DataType::Float, &[batch(), 3.into()])
        .output("Y", DataType::Float, &[batch(), 2.into()])
        .initializer(TensorProto::from_f32("W", &[3, 2], W.as_flattened()))
        .initializer(TensorProto::from_f32("B", &[2], &B))
        .node(NodeProto::new("MatMul", &["X", "W"], &["XW"]).with_name("matmul"))
        .node(NodeProto::new("Add", &["XW", "B"], &["Y"]).with_name("bias"))
        .build();
    model(graph, 17).encode_to_vec()
}

/// The same affine map, row by row.
fn reference(x: &[[f32; 3]]) -> Vec<f32> {
    x.iter()
        .flat_map(|row| (0..2).map(move |j| (0..3).map(|k| row[k] * W[k][j]).sum::<f32>() + B[j]))
        .collect()
}

#[test]
fn matmul_add_model_matches_rust_reference() {
    let mut session = session_from_memory(&affine_model()).unwrap();
    assert_eq!(session.inputs().len(), 1);
    assert_eq!(session.outputs().len(), 1);

    let x = [[1.0f32, 2.0, 3.0], [-0.5, 0.0, 4.0]]; // [2, 3]
    let input = Tensor::from_array(([2usize, 3], x.as_flattened().to_vec())).unwrap();
    let outputs = session.run(ort::inputs!["X" => input]).unwrap();
    let (shape, y) = outputs["Y"].try_extract_tensor::<f32>().unwrap();

    assert_eq!(&**shape, &[2i64, 2]);
    let want = reference(&x);
    for (i, (got, want)) in y.iter().zip(&want).enumerate() {
        assert!(
            (got - want).abs() <= 1e-6,
            "Y[{i}] = {got}, expected {want}"
        );
    }
}

#[test]
fn corrupt_model_is_an_error_not_a_panic() {
    let mut bytes = affine_model();
    bytes.truncate(bytes.len() / 2);
    bytes.extend_from_slice(b"\xff\xff\xff not protobuf");
    match session_from_memory(&bytes) {
        Err(OrtError::Session(e)) => assert!(!e.to_string().is_empty()),
        Err(other) => panic!("expected a session error, got {other:#?}"),
        Ok(_) => panic!("a corrupt model opened as a session"),
    }
}

#[test]
fn environment_is_shared_across_calls() {
    // ort allows one environment per process; the second call must reuse it, not fail.
    runtime::environment().unwrap();
    runtime::environment().unwrap();
}
