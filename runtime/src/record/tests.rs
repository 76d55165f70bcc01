//! Tests of the run record: encoding, schemas against the real structs, round trips.

#[test]
fn json_safe_refuses_what_would_need_escaping_in_every_build() {
    assert_eq!(
        super::writer::json_safe("camera/rgb_0").unwrap(),
        "camera/rgb_0"
    );
    for bad in ["a\"b", "new\nline", "back\\slash", "é"] {
        let err = super::writer::json_safe(bad).unwrap_err().to_string();
        assert!(err.contains("JSON escaping"), "{bad:?}: {err}");
    }
}
use super::*;

/// RFC 4648 section 10 test vectors.
#[test]
fn base64_rfc4648_vectors() {
    let cases = [
        ("", ""),
        ("f", "Zg=="),
        ("fo", "Zm8="),
        ("foo", "Zm9v"),
        ("foob", "Zm9vYg=="),
        ("fooba", "Zm9vYmE="),
        ("foobar", "Zm9vYmFy"),
    ];
    for (plain, coded) in cases {
        let mut out = Vec::new();
        base64_encode_into(plain.as_bytes(), &mut out);
        assert_eq!(out, coded.as_bytes(), "{plain}");
        assert_eq!(base64_decode(coded.as_bytes()).unwrap(), plain.as_bytes());
    }
    for bad in ["Zg=", "Zg==Zg==", "Z!==", "===="] {
        assert_eq!(base64_decode(bad.as_bytes()), None, "{bad}");
    }
    let all: Vec<u8> = (0..=255).collect();
    let mut out = Vec::new();
    base64_encode_into(&all, &mut out);
    assert_eq!(base64_decode(&out).unwrap(), all);
}

#[test]
fn compressed_image_json_has_the_foxglove_fields() {
    let img = CompressedImage {
        timestamp: Time::from_ns(1_500_000_000_123),
        frame_id: "camera".into(),
        data: vec![1, 2, 3],
        format: "png".into(),
    };
    let v: serde_json::Value = serde_json::to_value(&img).unwrap();
    assert_eq!(
        v,
        serde_json::json!({
            "timestamp": {"sec": 1500, "nsec": 123},
            "frame_id": "camera",
            "data": "AQID",
            "format": "png",
        })
    );
    let schema: serde_json::Value = serde_json::from_str(COMPRESSED_IMAGE_SCHEMA).unwrap();
    for field in ["timestamp", "frame_id", "data", "format"] {
        assert!(schema["properties"][field].is_object(), "{field}");
    }
    for s in [POLICY_STEP_SCHEMA, TELEMETRY_SCHEMA, RUN_META_SCHEMA] {
        serde_json::from_str::<serde_json::Value>(s).unwrap();
    }
}

#[test]
fn tmp_path_appends_to_the_file_name() {
    assert_eq!(
        tmp_path_for(Path::new("runs/a.mcap")),
        PathBuf::from("runs/a.mcap.tmp")
    );
}

#[test]
fn env_action_serializes_with_the_minerl_key_names() {
    let mut a = EnvAction::noop();
    a.forward = true;
    a.use_ = true;
    a.hotbar[3] = true;
    a.camera = [-2.5, 10.0];
    let json = serde_json::to_value(a).unwrap();
    assert_eq!(json["use"], true);
    assert!(json.get("use_").is_none());
    let back: EnvAction = serde_json::from_value(json).unwrap();
    assert_eq!(back, a);
}

/// The property names of a JSON schema object (recursing into nested `properties`), as
/// dotted paths.
fn schema_keys(v: &serde_json::Value, prefix: &str, out: &mut Vec<String>) {
    if let Some(props) = v.get("properties").and_then(|p| p.as_object()) {
        for (k, sub) in props {
            let path = format!("{prefix}{k}");
            out.push(path.clone());
            schema_keys(sub, &format!("{path}."), out);
        }
    }
}

/// The keys of a serialized value down to the depth the schema describes.
fn value_keys(
    v: &serde_json::Value,
    schema: &serde_json::Value,
    prefix: &str,
    out: &mut Vec<String>,
) {
    let (Some(obj), Some(props)) = (
        v.as_object(),
        schema.get("properties").and_then(|p| p.as_object()),
    ) else {
        return;
    };
    for (k, sub) in obj {
        let path = format!("{prefix}{k}");
        out.push(path.clone());
        if let Some(s) = props.get(k) {
            value_keys(sub, s, &format!("{path}."), out);
        }
    }
}

#[test]
fn the_json_schemas_describe_exactly_what_the_structs_serialize() {
    let step = PolicyStep {
        step: 3,
        frame_seq: 4,
        frame_stamp_ns: 5,
        agent_action: AgentAction::noop(),
        env_action: EnvAction::noop(),
        selection: ActionSelection::Greedy,
        visibility: Visibility {
            exist_prob: 0.5,
            point_yx: [0.1, 0.2],
            bbox: [0.0, 0.1, 0.2, 0.3],
        },
        timings_ms: StageTimings::default(),
        car_plan: vec!["forward 0.1 m".into()],
    };
    let tel = Telemetry {
        time_ms: 1,
        wheel_rad_s: [0.0; 4],
        x_m: 0.0,
        y_m: 0.0,
        yaw_rad: 0.0,
        camera_pitch_deg: 0.0,
        battery_mv: 7400,
        faults: 0,
        active_move_seq: 0,
        last_done_move_seq: 0,
        rx_errors: 0,
    };
    let cases = [
        (POLICY_STEP_SCHEMA, serde_json::to_value(&step).unwrap()),
        (TELEMETRY_SCHEMA, serde_json::to_value(tel).unwrap()),
        (
            RUN_META_SCHEMA,
            serde_json::to_value(RunMeta::default()).unwrap(),
        ),
    ];
    for (schema, value) in cases {
        let schema: serde_json::Value = serde_json::from_str(schema).unwrap();
        let (mut want, mut got) = (Vec::new(), Vec::new());
        schema_keys(&schema, "", &mut want);
        value_keys(&value, &schema, "", &mut got);
        want.sort();
        got.sort();
        assert_eq!(got, want, "{}", schema["title"]);
    }
}
