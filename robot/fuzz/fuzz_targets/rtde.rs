//! Any bytes into the RTDE decoder, as a client's stream reaches the twin and a controller's
//! reaches the client: framing, every request and reply, and a recipe's data. An error is
//! fine; a panic, hang or overflow is a bug. What decodes must encode and decode the same.
#![no_main]

use libfuzzer_sys::fuzz_target;
use twinpick_robot::rtde::{Recipe, Reply, Request, output_type, split_packet};

fuzz_target!(|data: &[u8]| {
    let mut rest = data;
    while let Ok(Some(packet)) = split_packet(rest) {
        if let Ok(request) = Request::decode(packet.command, packet.payload)
            && let Ok(bytes) = request.encode()
        {
            let again = split_packet(&bytes).expect("frames").expect("whole");
            assert_eq!(Request::decode(again.command, again.payload).ok(), Some(request));
        }
        let _ = Reply::decode(packet.command, packet.payload);
        if packet.length == 0 {
            break;
        }
        rest = &rest[packet.length.min(rest.len())..];
    }
    // The payload as data under a recipe named by its first bytes.
    let names: Vec<String> = ["timestamp", "actual_q", "robot_mode", "actual_digital_input_bits", "payload_cog", "joint_mode"]
        .iter()
        .take(data.first().map_or(0, |b| usize::from(b % 7)))
        .map(|s| s.to_string())
        .collect();
    let types: Vec<String> = names
        .iter()
        .map(|n| output_type(n).map_or("NOT_FOUND".into(), |t| t.name().to_string()))
        .collect();
    let payload = data.get(1..).unwrap_or(&[]);
    if let Ok(recipe) = Recipe::from_reply(1, &names, &types)
        && let Ok(values) = recipe.unpack(payload)
    {
        assert_eq!(recipe.pack(&values).ok().as_deref(), Some(payload));
    }
});
