//! Any text into the URScript readers the twin checks and runs client programs with (the
//! whole language's and the subset's), and any bytes into the secondary interface's script
//! assembler and robot-message reader. An error is fine; a
//! panic, hang or overflow is a bug. A program that reads must write and read back the same.
#![no_main]

use libfuzzer_sys::fuzz_target;
use twinpick_robot::secondary::{ScriptAssembler, split_message};
use twinpick_robot::urscript::parse;

fuzz_target!(|data: &[u8]| {
    let _ = split_message(data);
    if let Ok(scripts) = ScriptAssembler::default().push(data) {
        for s in scripts {
            let _ = parse(&s);
        }
    }
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = twinpick_robot::script::read(text);
    }
    if let Ok(text) = std::str::from_utf8(data)
        && let Ok(program) = parse(text)
    {
        let written = program.to_script();
        let back = parse(&written).expect("what we write we read");
        assert_eq!(back.body.len(), program.body.len());
        for ((_, a), (_, b)) in back.body.iter().zip(&program.body) {
            assert_eq!(a, b, "{written}");
        }
    }
});
