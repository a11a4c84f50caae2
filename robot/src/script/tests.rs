use super::ast::{BinaryOp, Expr, Kind, ProgramKind, Qualifier};
use super::*;

/// The constructs a client's control script uses, in the shapes it writes them: one
/// statement running into the next on a line, empty branches, `p` as a variable and as a pose,
/// threads started into globals and killed, keyword arguments.
const PROGRAM: &str = r#"def control():
    global offset = # injected below
0    global count = 0
    global target = p[0.1, -0.2, 0.3, 0, 3.14159, 0]
    global worker = 0

    def scale(p, factor):
        p[0] = p[0] * factor
        return p
    end

    def is_null(p):
        total = p[0] + p[1] + p[2]
        return (total < 0.0000000001)
    end

    thread mover():
        while (True):
            movej([0, -1.57, 1.57, -1.57, -1.57, 0], a=1.2, v=0.25)
            enter_critical
            worker = 0
            exit_critical
            break
        end
    end

    def step(cmd):
        if cmd == 1:
            global worker = run mover()
        elif cmd == 2:
            # nothing to do
        elif cmd == 3 or not cmd != 4:
            kill worker
            worker = 0
        else:
            textmsg("unknown: ", cmd)
        end
        return cmd != 255
    end

    for k in range(3):
        count = count + k % 2
    end
    keep = True
    while keep:
        keep = step(read_input_integer_register(offset + 0))
        sync()
    end
end
"#;

#[test]
fn a_whole_program_is_read_with_every_construct() {
    let program = read(PROGRAM).expect("reads");
    assert_eq!(program.kind, ProgramKind::Def);
    assert_eq!(program.name, "control");
    // `global offset = 0` was split over two lines with the next statement after the value.
    let Kind::Assign {
        place,
        value,
        qualifier,
    } = &program.body[0].kind
    else {
        panic!("{:?}", program.body[0]);
    };
    assert_eq!(place.name, "offset");
    assert_eq!(*value, Expr::Int(0));
    assert_eq!(*qualifier, Some(Qualifier::Global));
    assert_eq!(program.body[1].line, 3);
    assert!(matches!(
        &program.body[2].kind,
        Kind::Assign {
            value: Expr::Pose(_),
            ..
        }
    ));
    let names: Vec<&str> = program
        .body
        .iter()
        .filter_map(|s| match &s.kind {
            Kind::Def(f) | Kind::Thread(f) => Some(f.name.as_str()),
            _ => None,
        })
        .collect();
    assert_eq!(names, ["scale", "is_null", "mover", "step"]);
    // `p[0]` inside `scale` indexes its parameter.
    let Kind::Def(scale) = &program.body[4].kind else {
        panic!("scale");
    };
    let Kind::Assign { place, value, .. } = &scale.body[0].kind else {
        panic!("{:?}", scale.body[0]);
    };
    assert_eq!((place.name.as_str(), place.indices.len()), ("p", 1));
    assert!(matches!(value, Expr::Binary(BinaryOp::Multiply, _, _)));
    let Kind::Def(step) = &program.body[7].kind else {
        panic!("step");
    };
    let Kind::If {
        branches,
        otherwise,
    } = &step.body[0].kind
    else {
        panic!("if");
    };
    assert_eq!(branches.len(), 3);
    assert!(branches[1].1.is_empty(), "an elif with only a comment");
    assert_eq!(otherwise.len(), 1);
    assert!(matches!(step.body[1].kind, Kind::Return(Some(_))));
}

#[test]
fn bare_statements_are_a_program_of_their_own() {
    let program = read("movej([0,0,0,0,0,0], a=1, v=2, r=0)\nset_standard_digital_out(3, True)")
        .expect("reads");
    assert_eq!(program.kind, ProgramKind::Bare);
    assert_eq!(program.body.len(), 2);
    assert!(read("sec io():\n  set_tool_digital_out(0, False)\nend\n").is_ok());
}

#[test]
fn syntax_errors_name_their_line() {
    for (text, line, words) in [
        ("def a():\n  x = (1 + 2\n  y = 3\nend", 3, "expected `)`"),
        ("def a():\n  if x:\n    y = 1\n", 2, "no `end`"),
        (
            "def a():\n  x = 1\nend\nmovej([0,0,0,0,0,0])",
            4,
            "after the program's end",
        ),
        ("x = p[1, 2, 3]", 1, "six elements"),
        ("x = 1\nend = 2", 2, "nothing open"),
        ("def a():\n  3 = x\nend", 2, "only a variable"),
        ("def a():\n  for i in [1, 2]:\n  end\nend", 2, "range"),
    ] {
        let e = read(text).expect_err(text);
        assert_eq!(e.line, line, "{text:?}: {e}");
        assert!(e.reason.contains(words), "{text:?}: {e}");
    }
}

#[test]
fn calls_to_what_nobody_defined_are_refused_before_anything_runs() {
    let e =
        read("def a():\n  movej([0,0,0,0,0,0])\n  fly_to_the_moon(1)\nend").expect_err("unknown");
    assert_eq!(e.line, 3);
    assert!(e.reason.contains("fly_to_the_moon"), "{e}");
    let e = read("def a():\n  x = run nothing()\nend").expect_err("no such thread");
    assert!(e.reason.contains("nothing"), "{e}");
    let e = read("def a():\n  sleep(1, 2)\nend").expect_err("arity");
    assert!(e.reason.contains("takes 1 arguments, given 2"), "{e}");
    // A function the program defines later is known, with its defaults.
    assert!(
        read("def a():\n  b(1)\n  b(1, 2)\n  def b(x, y=0):\n    return x + y\n  end\nend").is_ok()
    );
    let e = read("def a():\n  b()\n  def b(x):\n  end\nend").expect_err("too few");
    assert!(e.reason.contains("takes 1 arguments, given 0"), "{e}");
}

#[test]
fn nesting_past_any_program_is_refused_not_overflowed() {
    for text in [
        format!("x = {}1{}", "(".repeat(5000), ")".repeat(5000)),
        format!("x = {}1", "-".repeat(5000)),
        format!("x = {}True", "not ".repeat(5000)),
        format!("{}x = 1{}", "if True:\n".repeat(5000), "\nend".repeat(5000)),
    ] {
        let e = read(&text).expect_err("too deep");
        assert!(e.reason.contains("nested deeper"), "{e}");
    }
}

proptest::proptest! {
    #[test]
    fn no_text_panics_the_reader(text in "\\PC{0,200}") {
        let _ = read(&text);
    }

    #[test]
    fn no_mix_of_its_own_words_panics_the_reader(
        words in proptest::collection::vec(
            proptest::sample::select(vec![
                "def", "thread", "end", "if", "elif", "else", "while", "for", "in", "range",
                "return", "global", "local", "run", "kill", "(", ")", "[", "]", ":", ",", "=",
                "==", "p", "x", "1", "2.5", "\"s\"", "-", "not", "and", "+", "\n",
            ]),
            0..60,
        )
    ) {
        let _ = read(&words.join(" "));
    }
}
