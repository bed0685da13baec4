//! docs/protocol.md agrees with the code: the parameter table, the example frames, the constants.

use glidewright_protocol::{encode_frame, message_type, Message, ParamResult, MAX_BODY_LEN, PARAMS, PROTOCOL_VERSION};

const DOC: &str = include_str!("../../../docs/protocol.md");

/// The parameter table as docs/protocol.md must show it, one row a parameter.
fn table_rows() -> Vec<String> {
    PARAMS
        .iter()
        .enumerate()
        .map(|(i, spec)| {
            let kind = if spec.read_only {
                "read-only"
            } else if spec.integer {
                "integer"
            } else {
                "real"
            };
            format!(
                "| {i} | `{}` | {} | {} | {} | {} | {kind} | {} |",
                spec.name, spec.unit, spec.min, spec.max, spec.default, spec.description
            )
        })
        .collect()
}

#[test]
fn the_parameter_table_matches_params() {
    let rows = table_rows();
    let missing: Vec<&String> = rows.iter().filter(|row| !DOC.contains(row.as_str())).collect();
    assert!(missing.is_empty(), "docs/protocol.md lacks these rows; its table should read:\n{}", rows.join("\n"));
    for spec in PARAMS {
        assert!(DOC.contains(&format!("`{}`", spec.name)), "{}", spec.name);
    }
    // No row for a parameter that is gone.
    let section = DOC.split("## Parameters").nth(1).unwrap().split("\n## ").next().unwrap();
    let table_rows = section
        .lines()
        .filter(|line| line.strip_prefix("| ").is_some_and(|rest| rest.starts_with(|c: char| c.is_ascii_digit())))
        .count();
    assert_eq!(table_rows, rows.len());
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect::<Vec<_>>().join(" ")
}

#[test]
fn the_example_frames_are_what_the_code_writes() {
    let set = Message::ParamSet { request_id: 1, index: 1, value: 120.0 };
    let wire = encode_frame(4, &set).unwrap();
    assert!(DOC.contains(&hex(&wire)), "set example should be {}", hex(&wire));
    let body = cobs::decode_vec(&wire[..wire.len() - 1]).unwrap();
    assert!(DOC.contains(&hex(&body)), "set body should be {}", hex(&body));

    let ack = Message::ParamAck { request_id: 1, index: 1, value: 120.0, result: ParamResult::Accepted };
    let wire = encode_frame(9, &ack).unwrap();
    assert!(DOC.contains(&hex(&wire)), "ack example should be {}", hex(&wire));
}

#[test]
fn the_constants_are_as_documented() {
    assert!(DOC.contains(&format!("current version is **{PROTOCOL_VERSION}**")));
    assert!(DOC.contains(&format!("at most {MAX_BODY_LEN} bytes")));
    for (name, code) in [
        ("Hello", message_type::HELLO),
        ("ParamListRequest", message_type::PARAM_LIST_REQUEST),
        ("ParamValue", message_type::PARAM_VALUE),
        ("ParamGet", message_type::PARAM_GET),
        ("ParamSet", message_type::PARAM_SET),
        ("ParamAck", message_type::PARAM_ACK),
        ("Command", message_type::COMMAND),
        ("CommandAck", message_type::COMMAND_ACK),
        ("Telemetry", message_type::TELEMETRY),
    ] {
        assert!(DOC.contains(&format!("### {name} (0x{code:02X})")), "{name}");
    }
}

#[test]
fn print_the_table() {
    // `cargo test -p glidewright-protocol --test docs print -- --nocapture` prints the rows to paste.
    for row in table_rows() {
        println!("{row}");
    }
}
