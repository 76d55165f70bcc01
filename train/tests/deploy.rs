//! `deploy/`: the Kubernetes manifests parse and carry the fields the scale-out relies on,
//! agree with each other (the NATS Service, its port, the store claim), and give
//! `rocket-train` only flags it accepts; the Slurm script is valid bash and does likewise.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;
use yaml_rust2::{Yaml, YamlLoader};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn docs(file: &str) -> Vec<Yaml> {
    let p = root().join("deploy/k8s").join(file);
    let text = std::fs::read_to_string(&p).unwrap();
    YamlLoader::load_from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn s<'a>(y: &'a Yaml, path: &[&str]) -> &'a Yaml {
    path.iter().fold(y, |y, k| &y[*k])
}

fn str_of(y: &Yaml) -> String {
    match y {
        Yaml::String(s) => s.clone(),
        Yaml::Integer(i) => i.to_string(),
        other => panic!("expected a string, got {other:?}"),
    }
}

/// The long flags `rocket-train SUB --help` lists.
fn flags(sub: &str) -> BTreeSet<String> {
    let out = Command::new(env!("CARGO_BIN_EXE_rocket-train"))
        .args([sub, "--help"])
        .output()
        .unwrap();
    assert!(out.status.success(), "rocket-train {sub} --help");
    String::from_utf8_lossy(&out.stdout)
        .split_whitespace()
        .filter(|w| w.starts_with("--"))
        .map(|w| {
            w.trim_end_matches(',')
                .split('=')
                .next()
                .unwrap()
                .to_string()
        })
        .collect()
}

fn check_args(sub: &str, args: &[String], what: &str) {
    let known = flags(sub);
    for a in args.iter().filter(|a| a.starts_with("--")) {
        assert!(
            known.contains(a.as_str()),
            "{what}: rocket-train {sub} has no flag {a}"
        );
    }
}

/// The rocket-train container of a Deployment: (args, resources).
fn container(d: &Yaml) -> (&Yaml, Vec<String>) {
    let c = &s(d, &["spec", "template", "spec", "containers"])[0];
    assert_eq!(c["command"][0].as_str(), Some("rocket-train"));
    let args = c["args"].as_vec().unwrap().iter().map(str_of).collect();
    (c, args)
}

fn after(args: &[String], flag: &str) -> String {
    let i = args
        .iter()
        .position(|a| a == flag)
        .unwrap_or_else(|| panic!("no {flag} in {args:?}"));
    args[i + 1].clone()
}

#[test]
fn kubernetes_manifests_are_consistent_and_use_real_flags() {
    let mut all = Vec::new();
    for f in ["nats.yaml", "store.yaml", "trainer.yaml", "workers.yaml"] {
        for d in docs(f) {
            for k in ["apiVersion", "kind"] {
                assert!(d[k].as_str().is_some(), "{f}: a document without {k}");
            }
            assert!(
                s(&d, &["metadata", "name"]).as_str().is_some(),
                "{f}: no metadata.name"
            );
            all.push(d);
        }
    }
    let kustom = &docs("kustomization.yaml")[0];
    let listed: Vec<&str> = kustom["resources"]
        .as_vec()
        .unwrap()
        .iter()
        .map(|y| y.as_str().unwrap())
        .collect();
    assert_eq!(
        listed,
        ["nats.yaml", "store.yaml", "trainer.yaml", "workers.yaml"]
    );
    let find = |kind: &str, name: &str| -> &Yaml {
        all.iter()
            .find(|d| {
                d["kind"].as_str() == Some(kind)
                    && s(d, &["metadata", "name"]).as_str() == Some(name)
            })
            .unwrap_or_else(|| panic!("no {kind} {name}"))
    };
    // NATS: JetStream on, its storage on a volume claim, the Service on 4222.
    let sts = find("StatefulSet", "nats");
    let nc = &s(sts, &["spec", "template", "spec", "containers"])[0];
    let nargs: Vec<String> = nc["args"].as_vec().unwrap().iter().map(str_of).collect();
    assert!(nargs.contains(&"-js".to_string()), "{nargs:?}");
    let sd = after(&nargs, "-sd");
    let mount = nc["volumeMounts"][0]["mountPath"].as_str().unwrap();
    assert!(
        sd.starts_with(mount),
        "JetStream stores in {sd}, outside the volume at {mount}"
    );
    assert_eq!(
        s(sts, &["spec", "volumeClaimTemplates"])[0]["metadata"]["name"].as_str(),
        nc["volumeMounts"][0]["name"].as_str()
    );
    let svc = find("Service", "nats");
    let port = svc["spec"]["ports"]
        .as_vec()
        .unwrap()
        .iter()
        .find(|p| p["name"].as_str() == Some("client"))
        .unwrap()["port"]
        .as_i64()
        .unwrap();
    let url = format!("nats://nats:{port}");
    find("PersistentVolumeClaim", "rocket-store");
    assert_eq!(
        find("PersistentVolumeClaim", "rocket-store")["spec"]["accessModes"][0].as_str(),
        Some("ReadWriteMany"),
        "the trainer and every worker mount the store"
    );
    let mut runs = BTreeSet::new();
    for (name, sub) in [("rocket-trainer", "trainer"), ("rocket-workers", "worker")] {
        let d = find("Deployment", name);
        let (c, args) = container(d);
        assert_eq!(args[0], sub);
        check_args(sub, &args[1..], name);
        assert_eq!(
            after(&args, "--nats"),
            url,
            "{name} must reach the NATS Service"
        );
        runs.insert(after(&args, "--run"));
        // The store path is the mounted claim.
        let store = after(&args, "--store");
        let vm = &c["volumeMounts"][0];
        assert!(store.starts_with(vm["mountPath"].as_str().unwrap()));
        let vol = &s(d, &["spec", "template", "spec", "volumes"])[0];
        assert_eq!(vol["name"].as_str(), vm["name"].as_str());
        assert_eq!(
            vol["persistentVolumeClaim"]["claimName"].as_str(),
            Some("rocket-store")
        );
        let sel = s(d, &["spec", "selector", "matchLabels", "app"]).as_str();
        assert_eq!(
            sel,
            s(d, &["spec", "template", "metadata", "labels", "app"]).as_str(),
            "{name}: selector"
        );
        assert!(
            c["resources"]["requests"]["cpu"].as_str().is_some(),
            "{name}: CPU request"
        );
    }
    assert_eq!(runs.len(), 1, "trainer and workers on one run: {runs:?}");
    let t = find("Deployment", "rocket-trainer");
    assert_eq!(t["spec"]["replicas"].as_i64(), Some(1));
    let (tc, targs) = container(t);
    assert_eq!(
        tc["resources"]["limits"]["nvidia.com/gpu"].as_i64(),
        Some(1)
    );
    assert_eq!(after(&targs, "--device"), "cuda");
    let w = find("Deployment", "rocket-workers");
    assert!(w["spec"]["replicas"].as_i64().unwrap() >= 1);
}

#[test]
fn the_slurm_script_is_valid_bash_with_real_flags() {
    let p = root().join("deploy/slurm/rocket-rl.sbatch");
    let ok = Command::new("bash").arg("-n").arg(&p).status().unwrap();
    assert!(ok.success(), "bash -n {}", p.display());
    let text = std::fs::read_to_string(&p).unwrap();
    assert!(text.contains("#SBATCH --nodes=4"));
    // Each rocket-train command line (joined over its continuation lines).
    let joined = text.replace("\\\n", " ");
    let mut seen = BTreeSet::new();
    for line in joined.lines() {
        let Some(i) = line.find("\"$ROCKET_TRAIN\" ") else {
            continue;
        };
        let words: Vec<String> = line[i..]
            .split_whitespace()
            .skip(1)
            .map(|w| w.to_string())
            .collect();
        let sub = words[0].clone();
        check_args(&sub, &words[1..], "rocket-rl.sbatch");
        assert!(words.contains(&"--nats".to_string()) && words.contains(&"--store".to_string()));
        seen.insert(sub);
    }
    assert_eq!(
        seen,
        BTreeSet::from(["trainer".to_string(), "worker".to_string()])
    );
    assert!(text.contains("-js"), "NATS runs with JetStream");
}
