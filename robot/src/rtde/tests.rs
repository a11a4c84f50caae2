use super::*;
use proptest::prelude::*;

/// ur_rtde's receive interface's 37 default outputs, in its order.
const UR_RTDE_DEFAULT: [&str; 37] = [
    "timestamp",
    "target_q",
    "target_qd",
    "target_qdd",
    "target_current",
    "target_moment",
    "actual_q",
    "actual_qd",
    "actual_current",
    "joint_control_output",
    "actual_TCP_pose",
    "actual_TCP_speed",
    "actual_TCP_force",
    "target_TCP_pose",
    "target_TCP_speed",
    "actual_digital_input_bits",
    "joint_temperatures",
    "actual_execution_time",
    "robot_mode",
    "joint_mode",
    "safety_mode",
    "actual_tool_accelerometer",
    "speed_scaling",
    "target_speed_fraction",
    "actual_momentum",
    "actual_main_voltage",
    "actual_robot_voltage",
    "actual_robot_current",
    "actual_joint_voltage",
    "actual_digital_output_bits",
    "runtime_state",
    "standard_analog_input0",
    "standard_analog_input1",
    "standard_analog_output0",
    "standard_analog_output1",
    "robot_status_bits",
    "safety_status_bits",
];

fn roundtrip_request(r: &Request) -> Request {
    let bytes = r.encode().expect("encodes");
    let packet = split_packet(&bytes).expect("frames").expect("whole");
    assert_eq!(packet.length, bytes.len());
    Request::decode(packet.command, packet.payload).expect("decodes")
}

#[test]
fn the_handshake_is_the_bytes_clients_send() {
    assert_eq!(
        Request::ProtocolVersion(2).encode().unwrap(),
        [0x00, 0x05, 0x56, 0x00, 0x02]
    );
    assert_eq!(
        Request::UrcontrolVersion.encode().unwrap(),
        [0x00, 0x03, 0x76]
    );
    assert_eq!(Request::Start.encode().unwrap(), [0x00, 0x03, 0x53]);
    let setup = Request::SetupOutputs {
        frequency_hz: 125.0,
        names: vec!["actual_q".into()],
    }
    .encode()
    .unwrap();
    assert_eq!(&setup[3..11], &[0x40, 0x5F, 0x40, 0, 0, 0, 0, 0]);
    assert_eq!(&setup[11..], b"actual_q");
}

#[test]
fn a_trailing_comma_is_no_name() {
    // ur_rtde ends its list with a comma; the empty token after it must not be answered.
    let mut payload = 125.0f64.to_be_bytes().to_vec();
    payload.extend_from_slice(b"timestamp,actual_q,");
    let r = Request::decode(Command::SetupOutputs, &payload).unwrap();
    assert_eq!(
        r,
        Request::SetupOutputs {
            frequency_hz: 125.0,
            names: vec!["timestamp".into(), "actual_q".into()]
        }
    );
    assert_eq!(roundtrip_request(&r), r);
}

#[test]
fn ur_rtde_s_default_list_packs_as_a_3_3_controller_streams_it() {
    let names: Vec<String> = UR_RTDE_DEFAULT.iter().map(|s| s.to_string()).collect();
    let types: Vec<String> = names
        .iter()
        .map(|n| {
            output_type(n)
                .map_or("NOT_FOUND", FieldType::name)
                .to_string()
        })
        .collect();
    let recipe = Recipe::from_reply(1, &names, &types).expect("every name known");
    // The 'U' packet: 3 header bytes, the recipe id, then the fields.
    assert_eq!(3 + 1 + recipe.size(), 952);
}

#[test]
fn an_unknown_or_taken_field_is_refused_by_name() {
    let names = vec!["actual_q".to_string(), "actual_wishes".to_string()];
    let err = Recipe::from_reply(1, &names, &["VECTOR6D".into(), "NOT_FOUND".into()]).unwrap_err();
    assert!(err.to_string().contains("actual_wishes"), "{err}");
    let err = Recipe::from_reply(1, &names[..1], &["IN_USE".into()]).unwrap_err();
    assert!(err.to_string().contains("in use"), "{err}");
    assert!(output_type("actual_wishes").is_none());
    assert_eq!(
        output_type("output_double_register_47"),
        Some(FieldType::Double)
    );
    assert!(output_type("output_double_register_48").is_none());
    assert_eq!(output_type("input_bit_register_64"), Some(FieldType::Bool));
    assert!(output_type("input_bit_register_63").is_none());
}

#[test]
fn data_packages_pack_and_unpack_by_their_recipe() {
    let names: Vec<String> = ["actual_q", "robot_mode", "runtime_state", "timestamp"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let types: Vec<String> = names
        .iter()
        .map(|n| output_type(n).unwrap().name().to_string())
        .collect();
    let recipe = Recipe::from_reply(3, &names, &types).unwrap();
    let values = vec![
        Value::Vector6d([0.0, -1.57, 1.2, -1.2, -1.57, 0.0]),
        Value::Int32(7),
        Value::Uint32(2),
        Value::Double(12.5),
    ];
    let payload = recipe.pack(&values).unwrap();
    assert_eq!(payload.len(), recipe.size());
    assert_eq!(recipe.unpack(&payload).unwrap(), values);
    let short = recipe.unpack(&payload[1..]).unwrap_err();
    assert!(short.to_string().contains("packs"), "{short}");
    let wrong = recipe
        .pack(&[
            Value::Int32(1),
            Value::Int32(7),
            Value::Uint32(2),
            Value::Double(0.0),
        ])
        .unwrap_err();
    assert!(wrong.to_string().contains("actual_q"), "{wrong}");
}

#[test]
fn replies_decode_as_clients_read_them() {
    let version = Reply::UrcontrolVersion {
        major: 3,
        minor: 15,
        bugfix: 7,
        build: 106331,
    };
    let bytes = version.encode().unwrap();
    assert_eq!(bytes.len(), 3 + 16);
    let packet = split_packet(&bytes).unwrap().unwrap();
    assert_eq!(
        Reply::decode(packet.command, packet.payload).unwrap(),
        version
    );
    let text = Reply::Text {
        message: "protective stop".into(),
        source: "twinpick".into(),
        level: 1,
    };
    let bytes = text.encode().unwrap();
    let packet = split_packet(&bytes).unwrap().unwrap();
    assert_eq!(Reply::decode(packet.command, packet.payload).unwrap(), text);
    assert!(Reply::decode(Command::Start, &[]).is_err());
    assert!(Reply::decode(Command::GetUrcontrolVersion, &[0; 15]).is_err());
    assert!(Reply::decode(Command::TextMessage, &[9, b'a']).is_err());
}

#[test]
fn framing_waits_for_whole_packets_and_refuses_impossible_ones() {
    let bytes = Request::Start.encode().unwrap();
    assert_eq!(split_packet(&bytes[..2]).unwrap(), None);
    let mut two = bytes.clone();
    two.extend_from_slice(&Request::Pause.encode().unwrap());
    let first = split_packet(&two).unwrap().unwrap();
    assert_eq!((first.command, first.length), (Command::Start, 3));
    assert_eq!(
        split_packet(&[0x00, 0x02, b'S']),
        Err(RtdeError::Undersized { size: 2 })
    );
    assert!(matches!(
        split_packet(&[0xFF, 0xFF, b'U']),
        Err(RtdeError::Oversized { .. })
    ));
    assert_eq!(
        split_packet(&[0x00, 0x03, b'X']),
        Err(RtdeError::UnknownCommand(b'X'))
    );
}

proptest! {
    #[test]
    fn nothing_a_peer_sends_panics_the_decoders(bytes in proptest::collection::vec(any::<u8>(), 0..64)) {
        if let Ok(Some(packet)) = split_packet(&bytes) {
            prop_assert!(packet.length <= bytes.len());
            let _ = Request::decode(packet.command, packet.payload);
            let _ = Reply::decode(packet.command, packet.payload);
        }
        for c in [Command::SetupOutputs, Command::TextMessage, Command::GetUrcontrolVersion, Command::DataPackage] {
            let _ = Request::decode(c, &bytes);
            let _ = Reply::decode(c, &bytes);
        }
    }

    #[test]
    fn any_values_come_back_as_packed(q in proptest::array::uniform6(-6.3f64..6.3), mode in any::<i32>(), bits in any::<u64>()) {
        let names: Vec<String> = ["actual_q", "robot_mode", "actual_digital_output_bits"].iter().map(|s| s.to_string()).collect();
        let types: Vec<String> = names.iter().map(|n| output_type(n).unwrap().name().to_string()).collect();
        let recipe = Recipe::from_reply(1, &names, &types).unwrap();
        let values = vec![Value::Vector6d(q), Value::Int32(mode), Value::Uint64(bits)];
        let packet = Reply::Data { recipe_id: 1, payload: recipe.pack(&values).unwrap() }.encode().unwrap();
        let whole = split_packet(&packet).unwrap().unwrap();
        let Reply::Data { recipe_id, payload } = Reply::decode(whole.command, whole.payload).unwrap() else {
            panic!("a data package");
        };
        prop_assert_eq!(recipe_id, 1);
        prop_assert_eq!(recipe.unpack(&payload).unwrap(), values);
    }
}
