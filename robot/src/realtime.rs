//! The real-time interface (port 30003) as bytes: the fixed packet a controller sends every
//! control period (8 ms on a CB3, 2 ms on an e-Series), every field a big-endian double after
//! the `int32` message size. The layout is the one of 5.10 and later (1,220 bytes); CB3 3.14
//! and 3.15 send its first 1,140, and older releases the same fields cut shorter still.
//! The fields that RTDE also streams are named here by their RTDE names, so that a controller
//! fills both interfaces from one reading of its state.

/// The size of a CB3 3.14-3.15 packet, header included.
pub const PACKET_BYTES: usize = 1140;
/// The size of a 5.10-and-later packet: the payload's mass, centre of gravity and inertia
/// after a 3.15's fields.
pub const LONGEST_PACKET_BYTES: usize = 1220;

/// A run of doubles in the packet: its byte offset, how many, and the RTDE field it carries
/// (`None`: a field RTDE does not have or the controller keeps for itself, sent as zeros).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Field {
    pub offset: usize,
    pub count: usize,
    pub name: &'static str,
    pub rtde: Option<&'static str>,
}

const fn field(
    offset: usize,
    count: usize,
    name: &'static str,
    rtde: Option<&'static str>,
) -> Field {
    Field {
        offset,
        count,
        name,
        rtde,
    }
}

/// Every field after the message size, in order; each starts where the one before ends.
pub const LAYOUT: [Field; 41] = [
    field(4, 1, "time", Some("timestamp")),
    field(12, 6, "q_target", Some("target_q")),
    field(60, 6, "qd_target", Some("target_qd")),
    field(108, 6, "qdd_target", Some("target_qdd")),
    field(156, 6, "i_target", Some("target_current")),
    field(204, 6, "m_target", Some("target_moment")),
    field(252, 6, "q_actual", Some("actual_q")),
    field(300, 6, "qd_actual", Some("actual_qd")),
    field(348, 6, "i_actual", Some("actual_current")),
    field(396, 6, "i_control", Some("joint_control_output")),
    field(444, 6, "tool_vector_actual", Some("actual_TCP_pose")),
    field(492, 6, "tcp_speed_actual", Some("actual_TCP_speed")),
    field(540, 6, "tcp_force", Some("actual_TCP_force")),
    field(588, 6, "tool_vector_target", Some("target_TCP_pose")),
    field(636, 6, "tcp_speed_target", Some("target_TCP_speed")),
    field(
        684,
        1,
        "digital_input_bits",
        Some("actual_digital_input_bits"),
    ),
    field(692, 6, "motor_temperatures", Some("joint_temperatures")),
    field(740, 1, "controller_timer", Some("actual_execution_time")),
    field(748, 1, "test_value", None),
    field(756, 1, "robot_mode", Some("robot_mode")),
    field(764, 6, "joint_modes", Some("joint_mode")),
    field(812, 1, "safety_mode", Some("safety_mode")),
    field(820, 6, "ur_internal_0", None),
    field(
        868,
        3,
        "tool_accelerometer",
        Some("actual_tool_accelerometer"),
    ),
    field(892, 6, "ur_internal_1", None),
    field(940, 1, "speed_scaling", Some("speed_scaling")),
    field(948, 1, "linear_momentum_norm", Some("actual_momentum")),
    field(956, 2, "ur_internal_2", None),
    field(972, 1, "v_main", Some("actual_main_voltage")),
    field(980, 1, "v_robot", Some("actual_robot_voltage")),
    field(988, 1, "i_robot", Some("actual_robot_current")),
    field(996, 6, "v_actual", Some("actual_joint_voltage")),
    field(
        1044,
        1,
        "digital_outputs",
        Some("actual_digital_output_bits"),
    ),
    field(1052, 1, "program_state", Some("runtime_state")),
    field(1060, 3, "elbow_position", Some("elbow_position")),
    field(1084, 3, "elbow_velocity", Some("elbow_velocity")),
    field(1108, 1, "safety_status", Some("safety_status")),
    field(1116, 3, "ur_internal_3", None),
    field(1140, 1, "payload_mass", Some("payload")),
    field(1148, 3, "payload_cog", Some("payload_cog")),
    field(1172, 6, "payload_inertia", Some("payload_inertia")),
];

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RealtimeError {
    #[error("real-time packet of {got} bytes: expected at least the {need} its fields take")]
    Short { got: usize, need: usize },
    #[error("real-time packet says it is {said} bytes and {got} came")]
    SizeMismatch { said: usize, got: usize },
}

/// The packet of `bytes` (a release's size: the fields that fit) with each field's doubles
/// from `values` (by field, in [`LAYOUT`]'s order; a field given fewer doubles than it holds is
/// padded with zeros).
pub fn encode(values: &[Vec<f64>; LAYOUT.len()], bytes: usize) -> Vec<u8> {
    let mut out = Vec::with_capacity(bytes);
    out.extend_from_slice(&(bytes as i32).to_be_bytes());
    for (f, v) in LAYOUT.iter().zip(values) {
        if f.offset + 8 * f.count > bytes {
            break;
        }
        for k in 0..f.count {
            out.extend_from_slice(&v.get(k).copied().unwrap_or(0.0).to_be_bytes());
        }
    }
    out
}

/// A field's doubles in a packet, by its name in [`LAYOUT`].
pub fn read(packet: &[u8], name: &str) -> Result<Option<Vec<f64>>, RealtimeError> {
    if packet.len() < 4 {
        return Err(RealtimeError::Short {
            got: packet.len(),
            need: 4,
        });
    }
    let said = i32::from_be_bytes([packet[0], packet[1], packet[2], packet[3]]);
    let said = usize::try_from(said).unwrap_or(0);
    if said != packet.len() {
        return Err(RealtimeError::SizeMismatch {
            said,
            got: packet.len(),
        });
    }
    let Some(f) = LAYOUT.iter().find(|f| f.name == name) else {
        return Ok(None);
    };
    let end = f.offset + 8 * f.count;
    let bytes = packet.get(f.offset..end).ok_or(RealtimeError::Short {
        got: packet.len(),
        need: end,
    })?;
    Ok(Some(
        bytes
            .chunks_exact(8)
            .map(|c| f64::from_be_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
            .collect(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fields_tile_the_packet_to_its_size() {
        let mut at = 4;
        for f in LAYOUT {
            assert_eq!(
                f.offset, at,
                "{} starts where the field before ends",
                f.name
            );
            at += 8 * f.count;
        }
        assert_eq!(at, LONGEST_PACKET_BYTES);
        // A 3.15 packet ends on a field's end.
        assert!(
            LAYOUT
                .iter()
                .any(|f| f.offset + 8 * f.count == PACKET_BYTES)
        );
    }

    #[test]
    fn a_field_written_is_read_back() {
        let mut values: [Vec<f64>; LAYOUT.len()] = std::array::from_fn(|_| Vec::new());
        values[6] = vec![0.1, -1.2, 1.9, -2.2, -1.5, 0.7];
        values[15] = vec![65536.0 + 3.0];
        values[38] = vec![1.5];
        let packet = encode(&values, PACKET_BYTES);
        assert_eq!(packet.len(), PACKET_BYTES);
        assert!(read(&packet, "payload_mass").is_err(), "past a 3.15 packet");
        let longest = encode(&values, LONGEST_PACKET_BYTES);
        assert_eq!(longest.len(), LONGEST_PACKET_BYTES);
        assert_eq!(read(&longest, "payload_mass"), Ok(Some(vec![1.5])));
        assert_eq!(read(&longest, "q_actual"), Ok(Some(values[6].clone())));
        assert_eq!(read(&packet, "q_actual"), Ok(Some(values[6].clone())));
        assert_eq!(read(&packet, "digital_input_bits"), Ok(Some(vec![65539.0])));
        assert_eq!(read(&packet, "qd_actual"), Ok(Some(vec![0.0; 6])));
        assert_eq!(read(&packet, "no_such_field"), Ok(None));
        assert!(matches!(
            read(&packet[..100], "time"),
            Err(RealtimeError::SizeMismatch {
                said: 1140,
                got: 100
            })
        ));
    }
}
