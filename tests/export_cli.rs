//! `platoon export LOG --mcap FILE`, read back with the mcap crate's own reader: one
//! message per vehicle per tick and one platoon message per tick, times increasing in
//! simulated nanoseconds, every value the log's, schemas that describe the messages.

mod common;

use std::collections::BTreeMap;

use serde_json::Value;

#[test]
fn an_exported_mcap_file_reads_back_as_the_log() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("case3.log");
    common::sim(
        &common::config("case3-dh-dhsmpc"),
        &log,
        &["--duration", "5", "--set", "shield.enabled=true"],
    );
    let out = dir.path().join("case3.mcap");
    let (code, _, stderr) = common::platoon_output(&[
        "export",
        log.to_str().unwrap(),
        "--mcap",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    let run = platoon_files::read_log(&log).unwrap();
    let bytes = std::fs::read(&out).unwrap();

    let mut by_topic: BTreeMap<String, Vec<(u64, Value)>> = BTreeMap::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        assert_eq!(message.log_time, message.publish_time);
        assert_eq!(message.channel.message_encoding, "json");
        let schema = message.channel.schema.as_ref().expect("a schema");
        assert_eq!(schema.encoding, "jsonschema");
        let schema: Value = serde_json::from_slice(&schema.data).unwrap();
        let value: Value = serde_json::from_slice(&message.data).unwrap();
        // Every field of a message is a property of its schema, and the other way round.
        let properties = schema["properties"].as_object().unwrap();
        for key in value.as_object().unwrap().keys() {
            assert!(properties.contains_key(key), "{key} in the schema");
        }
        for key in schema["required"].as_array().unwrap() {
            assert!(
                value.get(key.as_str().unwrap()).is_some(),
                "{key} in the message"
            );
        }
        by_topic
            .entry(message.channel.topic.clone())
            .or_default()
            .push((message.log_time, value));
    }
    let ticks = run.ticks.len();
    assert_eq!(ticks, 50);
    assert_eq!(by_topic.len(), 10 + 1, "ten vehicles and the platoon");
    for (topic, messages) in &by_topic {
        assert_eq!(messages.len(), ticks, "{topic}: one message per tick");
        assert!(
            messages.windows(2).all(|w| w[0].0 < w[1].0),
            "{topic}: increasing"
        );
        // Time in simulated nanoseconds: the state after tick t is at (t + 1) ts.
        assert_eq!(messages[0].0, 100_000_000, "{topic}");
    }
    for i in 0..10 {
        for (record, (_, m)) in run.ticks.iter().zip(&by_topic[&format!("/vehicle/{i}")]) {
            let v = &record.vehicles[i];
            assert_eq!(m["tick"], record.tick);
            assert_eq!(m["speed"].as_f64(), Some(v.speed));
            assert_eq!(m["position"].as_f64(), Some(v.position));
            assert_eq!(m["input"].as_f64(), Some(v.input));
            assert_eq!(m["gap"].as_f64(), v.gap);
            assert_eq!(m["mode"], u8::from(v.mode));
            assert_eq!(m["shield"].as_u64(), v.shield.map(|s| u64::from(s.acted)));
        }
    }
    for (record, (_, m)) in run.ticks.iter().zip(&by_topic["/platoon"]) {
        let smallest = record.vehicles[1..]
            .iter()
            .filter_map(|v| v.gap)
            .fold(f64::INFINITY, f64::min);
        assert_eq!(m["min_gap"].as_f64(), Some(smallest));
        let delivered = record.deliveries.iter().filter(|d| d.delivered).count();
        assert_eq!(m["packets_delivered"], delivered);
    }
    // The run's identity travels with it.
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("a summary section");
    assert_eq!(summary.stats.unwrap().message_count, (ticks * 11) as u64);
}

#[test]
fn export_refuses_bad_input_before_writing() {
    let dir = tempfile::tempdir().unwrap();
    let junk = dir.path().join("junk.log");
    std::fs::write(&junk, b"not a run log").unwrap();
    let out = dir.path().join("x.mcap");
    let (code, _, stderr) = common::platoon_output(&[
        "export",
        junk.to_str().unwrap(),
        "--mcap",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("junk.log"), "{stderr}");
    assert_eq!(stderr.trim_end().lines().count(), 1);
    assert!(!out.exists(), "nothing written");
    let (code, _, stderr) = common::platoon_output(&[
        "export",
        junk.to_str().unwrap(),
        "--mcap",
        dir.path().join("x.bag").to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("--mcap"), "{stderr}");
}
