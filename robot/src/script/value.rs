//! URScript's values and what its operators do with them.

use std::fmt;

#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// What a function without `return` gives.
    None,
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
    /// An array: numbers, booleans or strings.
    List(Vec<Value>),
    /// `p[x, y, z, rx, ry, rz]`, metres and a rotation vector.
    Pose([f64; 6]),
    /// A running thread's handle, as `run` gives it.
    Thread(u32),
}

impl Value {
    pub fn type_name(&self) -> &'static str {
        match self {
            Value::None => "nothing",
            Value::Bool(_) => "a bool",
            Value::Int(_) => "an int",
            Value::Float(_) => "a float",
            Value::Str(_) => "a string",
            Value::List(_) => "a list",
            Value::Pose(_) => "a pose",
            Value::Thread(_) => "a thread",
        }
    }

    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Value::Int(v) => Some(*v as f64),
            Value::Float(v) => Some(*v),
            Value::Bool(b) => Some(f64::from(u8::from(*b))),
            _ => None,
        }
    }

    /// An int, or a float with an integer value (what a register or an index takes).
    pub fn as_i64(&self) -> Option<i64> {
        match self {
            Value::Int(v) => Some(*v),
            Value::Float(v) if v.fract() == 0.0 && v.abs() < 9.0e15 => Some(*v as i64),
            Value::Bool(b) => Some(i64::from(*b)),
            _ => None,
        }
    }

    /// Six numbers from a list or a pose.
    pub fn as_six(&self) -> Option<[f64; 6]> {
        match self {
            Value::Pose(p) => Some(*p),
            Value::List(items) if items.len() == 6 => {
                let mut out = [0.0; 6];
                for (o, v) in out.iter_mut().zip(items) {
                    *o = v.as_f64()?;
                }
                Some(out)
            }
            _ => None,
        }
    }

    /// Three numbers from a list.
    pub fn as_three(&self) -> Option<[f64; 3]> {
        match self {
            Value::List(items) if items.len() == 3 => {
                let mut out = [0.0; 3];
                for (o, v) in out.iter_mut().zip(items) {
                    *o = v.as_f64()?;
                }
                Some(out)
            }
            _ => None,
        }
    }

    pub fn list_of(values: &[f64]) -> Value {
        Value::List(values.iter().map(|&v| Value::Float(v)).collect())
    }

    /// What `if` and `while` take as true.
    pub fn truth(&self) -> Result<bool, String> {
        match self {
            Value::Bool(b) => Ok(*b),
            Value::Int(v) => Ok(*v != 0),
            Value::Float(v) => Ok(*v != 0.0),
            other => Err(format!("{} is not a condition", other.type_name())),
        }
    }
}

/// How `textmsg` and `to_str` write a value, as the controller's log shows it.
impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::None => write!(f, "None"),
            Value::Bool(b) => write!(f, "{}", if *b { "True" } else { "False" }),
            Value::Int(v) => write!(f, "{v}"),
            Value::Float(v) => write!(f, "{v:.6}"),
            Value::Str(s) => write!(f, "{s}"),
            Value::List(items) => {
                write!(f, "[")?;
                for (k, v) in items.iter().enumerate() {
                    if k > 0 {
                        write!(f, ", ")?;
                    }
                    write!(f, "{v}")?;
                }
                write!(f, "]")
            }
            Value::Pose(p) => write!(
                f,
                "p[{:.6}, {:.6}, {:.6}, {:.6}, {:.6}, {:.6}]",
                p[0], p[1], p[2], p[3], p[4], p[5]
            ),
            Value::Thread(id) => write!(f, "thread {id}"),
        }
    }
}

fn numbers(a: &Value, b: &Value, what: &str) -> Result<(f64, f64), String> {
    match (a.as_f64(), b.as_f64()) {
        (Some(x), Some(y)) => Ok((x, y)),
        _ => Err(format!(
            "cannot {what} {} and {}",
            a.type_name(),
            b.type_name()
        )),
    }
}

/// `a + b`, `a - b`, `a * b`: ints stay ints (an overflow is an error), anything with a float is
/// a float.
pub fn arithmetic(op: char, a: &Value, b: &Value) -> Result<Value, String> {
    if let (Value::Int(x), Value::Int(y)) = (a, b) {
        let r = match op {
            '+' => x.checked_add(*y),
            '-' => x.checked_sub(*y),
            '*' => x.checked_mul(*y),
            '%' => {
                if *y == 0 {
                    return Err("remainder of a division by zero".into());
                }
                x.checked_rem_euclid(*y)
            }
            _ => {
                if *y == 0 {
                    return Err("division by zero".into());
                }
                // An exact quotient stays an int; any other is the float it is.
                if x % y == 0 {
                    x.checked_div(*y)
                } else {
                    return Ok(Value::Float(*x as f64 / *y as f64));
                }
            }
        };
        return r
            .map(Value::Int)
            .ok_or_else(|| format!("integer overflow in {x} {op} {y}"));
    }
    if op == '+'
        && let (Value::Str(x), Value::Str(y)) = (a, b)
    {
        return Ok(Value::Str(format!("{x}{y}")));
    }
    let what = match op {
        '+' => "add",
        '-' => "subtract",
        '*' => "multiply",
        '%' => "take the remainder of",
        _ => "divide",
    };
    let (x, y) = numbers(a, b, what)?;
    let r = match op {
        '+' => x + y,
        '-' => x - y,
        '*' => x * y,
        '%' => {
            if y == 0.0 {
                return Err("remainder of a division by zero".into());
            }
            x.rem_euclid(y)
        }
        _ => {
            if y == 0.0 {
                return Err("division by zero".into());
            }
            x / y
        }
    };
    Ok(Value::Float(r))
}

pub fn equal(a: &Value, b: &Value) -> bool {
    match (a, b) {
        (Value::List(x), Value::List(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(p, q)| equal(p, q))
        }
        (Value::Pose(x), Value::Pose(y)) => x == y,
        (Value::Str(x), Value::Str(y)) => x == y,
        (Value::Thread(x), Value::Thread(y)) => x == y,
        (Value::None, Value::None) => true,
        _ => match (a.as_f64(), b.as_f64()) {
            (Some(x), Some(y)) => x == y,
            _ => false,
        },
    }
}

/// `<`, `<=`, `>`, `>=` on numbers.
pub fn order(op: &str, a: &Value, b: &Value) -> Result<bool, String> {
    let (x, y) = numbers(a, b, "compare")?;
    Ok(match op {
        "<" => x < y,
        "<=" => x <= y,
        ">" => x > y,
        _ => x >= y,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ints_stay_ints_until_a_float_or_an_inexact_quotient() {
        assert_eq!(
            arithmetic('+', &Value::Int(2), &Value::Int(3)),
            Ok(Value::Int(5))
        );
        assert_eq!(
            arithmetic('/', &Value::Int(6), &Value::Int(3)),
            Ok(Value::Int(2))
        );
        assert_eq!(
            arithmetic('/', &Value::Int(5), &Value::Int(2)),
            Ok(Value::Float(2.5))
        );
        assert_eq!(
            arithmetic('*', &Value::Int(2), &Value::Float(0.5)),
            Ok(Value::Float(1.0))
        );
        assert_eq!(
            arithmetic('%', &Value::Int(-1), &Value::Int(3)),
            Ok(Value::Int(2))
        );
        assert!(arithmetic('/', &Value::Int(1), &Value::Int(0)).is_err());
        assert!(arithmetic('*', &Value::Int(i64::MAX), &Value::Int(2)).is_err());
        assert!(arithmetic('+', &Value::Pose([0.0; 6]), &Value::Int(1)).is_err());
    }

    #[test]
    fn equality_and_order() {
        assert!(equal(&Value::Int(1), &Value::Float(1.0)));
        assert!(equal(
            &Value::List(vec![Value::Int(1), Value::Bool(true)]),
            &Value::List(vec![Value::Float(1.0), Value::Bool(true)])
        ));
        assert!(!equal(&Value::Str("a".into()), &Value::Int(1)));
        assert_eq!(order("<", &Value::Int(1), &Value::Float(1.5)), Ok(true));
        assert!(order("<", &Value::Str("a".into()), &Value::Int(1)).is_err());
    }
}
