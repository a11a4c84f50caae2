//! The built-ins that only compute: maths, poses, strings and lists. They run where the
//! program runs, without the controller; everything that reads or moves the robot is the
//! controller's (`crate::script::machine::Host`).

use super::value::Value;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// A call's arguments by position, keyword arguments resolved to their positions by `names`.
#[derive(Debug, Clone, PartialEq)]
pub struct Args {
    pub values: Vec<Value>,
}

impl Args {
    /// Orders `given` (positional, then named) by the built-in's parameter `names`.
    pub fn resolve(given: Vec<(Option<String>, Value)>, names: &[&str]) -> Result<Args, String> {
        let mut values: Vec<Option<Value>> = vec![None; names.len().max(given.len())];
        let mut next = 0;
        for (name, v) in given {
            let slot = match name {
                None => {
                    let k = next;
                    next += 1;
                    k
                }
                Some(n) => names
                    .iter()
                    .position(|p| *p == n)
                    .ok_or_else(|| format!("no parameter `{n}` (it takes {})", names.join(", ")))?,
            };
            if slot >= values.len() {
                values.resize(slot + 1, None);
            }
            if values[slot].is_some() {
                return Err(format!("`{}` given twice", names.get(slot).unwrap_or(&"?")));
            }
            values[slot] = Some(v);
        }
        // Parameters left out stay `None`: the built-in takes its default.
        Ok(Args {
            values: values
                .into_iter()
                .map(|v| v.unwrap_or(Value::None))
                .collect(),
        })
    }

    pub fn get(&self, k: usize) -> &Value {
        self.values.get(k).unwrap_or(&Value::None)
    }

    pub fn given(&self, k: usize) -> bool {
        !matches!(self.get(k), Value::None)
    }

    pub fn number(&self, k: usize, what: &str) -> Result<f64, String> {
        self.get(k)
            .as_f64()
            .ok_or_else(|| format!("{what}: expected a number, got {}", self.get(k).type_name()))
    }

    pub fn number_or(&self, k: usize, what: &str, default: f64) -> Result<f64, String> {
        if self.given(k) {
            self.number(k, what)
        } else {
            Ok(default)
        }
    }

    pub fn int(&self, k: usize, what: &str) -> Result<i64, String> {
        self.get(k)
            .as_i64()
            .ok_or_else(|| format!("{what}: expected an int, got {}", self.get(k).type_name()))
    }

    pub fn six(&self, k: usize, what: &str) -> Result<[f64; 6], String> {
        self.get(k).as_six().ok_or_else(|| {
            format!(
                "{what}: expected a pose or six numbers, got {}",
                self.get(k).type_name()
            )
        })
    }

    pub fn pose(&self, k: usize, what: &str) -> Result<Isometry3<f64>, String> {
        Ok(isometry(&self.six(k, what)?))
    }
}

pub fn isometry(p: &[f64; 6]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p[0], p[1], p[2]),
        UnitQuaternion::from_scaled_axis(Vector3::new(p[3], p[4], p[5])),
    )
}

pub fn pose_of(t: &Isometry3<f64>) -> Value {
    let r = t.rotation.scaled_axis();
    Value::Pose([
        t.translation.x,
        t.translation.y,
        t.translation.z,
        r.x,
        r.y,
        r.z,
    ])
}

fn unary(a: &Args, f: impl Fn(f64) -> f64, name: &str) -> Result<Value, String> {
    Ok(Value::Float(f(a.number(0, name)?)))
}

/// The names of the pure built-ins' parameters, for keyword arguments.
fn params(name: &str) -> &'static [&'static str] {
    match name {
        "atan2" => &["y", "x"],
        "pow" => &["base", "exponent"],
        "log" => &["b", "f"],
        "pose_trans" => &["p_from", "p_from_to"],
        "pose_add" => &["p_1", "p_2"],
        "pose_sub" => &["p_to", "p_from"],
        "interpolate_pose" => &["p_from", "p_to", "alpha"],
        "point_dist" => &["p_from", "p_to"],
        "str_cat" => &["op1", "op2"],
        _ => &["x"],
    }
}

/// Runs the pure built-in `name`, or `None` when `name` is not one.
pub fn call(name: &str, given: Vec<(Option<String>, Value)>) -> Option<Result<Value, String>> {
    if !is_pure(name) {
        return None;
    }
    Some(Args::resolve(given, params(name)).and_then(|a| run(name, &a)))
}

pub fn is_pure(name: &str) -> bool {
    matches!(
        name,
        "sin"
            | "cos"
            | "tan"
            | "asin"
            | "acos"
            | "atan"
            | "atan2"
            | "sqrt"
            | "pow"
            | "log"
            | "floor"
            | "ceil"
            | "round"
            | "norm"
            | "normalize"
            | "length"
            | "d2r"
            | "r2d"
            | "to_num"
            | "to_str"
            | "str_cat"
            | "str_len"
            | "binary_list_to_integer"
            | "integer_to_binary_list"
            | "pose_trans"
            | "pose_inv"
            | "pose_add"
            | "pose_sub"
            | "interpolate_pose"
            | "point_dist"
            | "rotvec2rpy"
            | "rpy2rotvec"
    )
}

fn run(name: &str, a: &Args) -> Result<Value, String> {
    match name {
        "sin" => unary(a, f64::sin, name),
        "cos" => unary(a, f64::cos, name),
        "tan" => unary(a, f64::tan, name),
        "asin" => unary(a, f64::asin, name),
        "acos" => unary(a, f64::acos, name),
        "atan" => unary(a, f64::atan, name),
        "atan2" => Ok(Value::Float(a.number(0, name)?.atan2(a.number(1, name)?))),
        "sqrt" => {
            let x = a.number(0, name)?;
            if x < 0.0 {
                return Err(format!("sqrt of {x}"));
            }
            Ok(Value::Float(x.sqrt()))
        }
        "pow" => Ok(Value::Float(a.number(0, name)?.powf(a.number(1, name)?))),
        "log" => Ok(Value::Float(a.number(1, name)?.log(a.number(0, name)?))),
        "floor" => Ok(Value::Int(a.number(0, name)?.floor() as i64)),
        "ceil" => Ok(Value::Int(a.number(0, name)?.ceil() as i64)),
        "round" => Ok(Value::Int(a.number(0, name)?.round() as i64)),
        "d2r" => unary(a, f64::to_radians, name),
        "r2d" => unary(a, f64::to_degrees, name),
        "norm" => match a.get(0) {
            Value::Pose(p) => Ok(Value::Float(
                (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt(),
            )),
            Value::List(items) => {
                let mut s = 0.0;
                for v in items {
                    let x = v.as_f64().ok_or("norm: a list of numbers")?;
                    s += x * x;
                }
                Ok(Value::Float(s.sqrt()))
            }
            v => Ok(Value::Float(
                v.as_f64().ok_or("norm: a number, list or pose")?.abs(),
            )),
        },
        "normalize" => {
            let Value::List(items) = a.get(0) else {
                return Err("normalize: a list of numbers".into());
            };
            let xs: Option<Vec<f64>> = items.iter().map(Value::as_f64).collect();
            let xs = xs.ok_or("normalize: a list of numbers")?;
            let n = xs.iter().map(|x| x * x).sum::<f64>().sqrt();
            if n == 0.0 {
                return Err("normalize: a zero vector".into());
            }
            Ok(Value::list_of(
                &xs.iter().map(|x| x / n).collect::<Vec<_>>(),
            ))
        }
        "length" => match a.get(0) {
            Value::List(items) => Ok(Value::Int(items.len() as i64)),
            Value::Pose(_) => Ok(Value::Int(6)),
            Value::Str(s) => Ok(Value::Int(s.len() as i64)),
            v => Err(format!("length of {}", v.type_name())),
        },
        "to_num" => match a.get(0) {
            Value::Str(s) => {
                let t = s.trim();
                t.parse::<i64>()
                    .map(Value::Int)
                    .or_else(|_| t.parse::<f64>().map(Value::Float))
                    .map_err(|_| format!("to_num: {s:?} is not a number"))
            }
            v => Err(format!("to_num of {}", v.type_name())),
        },
        "to_str" => Ok(Value::Str(a.get(0).to_string())),
        "str_cat" => Ok(Value::Str(format!("{}{}", a.get(0), a.get(1)))),
        "str_len" => match a.get(0) {
            Value::Str(s) => Ok(Value::Int(s.chars().count() as i64)),
            v => Err(format!("str_len of {}", v.type_name())),
        },
        "binary_list_to_integer" => {
            let Value::List(items) = a.get(0) else {
                return Err("binary_list_to_integer: a list of bools".into());
            };
            let mut v: i64 = 0;
            for (k, b) in items.iter().enumerate().take(31) {
                if b.truth()? {
                    v |= 1 << k;
                }
            }
            Ok(Value::Int(v))
        }
        "integer_to_binary_list" => {
            let x = a.int(0, name)?;
            Ok(Value::List(
                (0..32).map(|k| Value::Bool(x >> k & 1 == 1)).collect(),
            ))
        }
        "pose_trans" => Ok(pose_of(&(a.pose(0, name)? * a.pose(1, name)?))),
        "pose_inv" => Ok(pose_of(&a.pose(0, name)?.inverse())),
        "pose_add" => {
            let (p, q) = (a.pose(0, name)?, a.pose(1, name)?);
            Ok(pose_of(&Isometry3::from_parts(
                Translation3::from(p.translation.vector + q.translation.vector),
                p.rotation * q.rotation,
            )))
        }
        "pose_sub" => {
            let (to, from) = (a.pose(0, name)?, a.pose(1, name)?);
            Ok(pose_of(&Isometry3::from_parts(
                Translation3::from(to.translation.vector - from.translation.vector),
                to.rotation * from.rotation.inverse(),
            )))
        }
        "interpolate_pose" => {
            let (from, to) = (a.pose(0, name)?, a.pose(1, name)?);
            let alpha = a.number(2, name)?;
            Ok(pose_of(&from.lerp_slerp(&to, alpha)))
        }
        "point_dist" => {
            let (from, to) = (a.six(0, name)?, a.six(1, name)?);
            Ok(Value::Float(
                ((from[0] - to[0]).powi(2) + (from[1] - to[1]).powi(2) + (from[2] - to[2]).powi(2))
                    .sqrt(),
            ))
        }
        "rotvec2rpy" => {
            let r = a
                .get(0)
                .as_three()
                .or_else(|| a.get(0).as_six().map(|p| [p[3], p[4], p[5]]));
            let r = r.ok_or("rotvec2rpy: a rotation vector [rx, ry, rz]")?;
            let (roll, pitch, yaw) =
                UnitQuaternion::from_scaled_axis(Vector3::new(r[0], r[1], r[2])).euler_angles();
            Ok(Value::list_of(&[roll, pitch, yaw]))
        }
        "rpy2rotvec" => {
            let r = a
                .get(0)
                .as_three()
                .ok_or("rpy2rotvec: [roll, pitch, yaw]")?;
            let v = UnitQuaternion::from_euler_angles(r[0], r[1], r[2]).scaled_axis();
            Ok(Value::list_of(&[v.x, v.y, v.z]))
        }
        _ => Err(format!("`{name}` is not a pure built-in")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(v: &Value) -> [f64; 6] {
        v.as_six().expect("a pose")
    }

    #[test]
    fn pose_functions_compose_as_transforms() {
        let a = Value::Pose([0.1, 0.2, 0.3, 0.0, 0.0, std::f64::consts::FRAC_PI_2]);
        let b = Value::Pose([0.5, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let t = call("pose_trans", vec![(None, a.clone()), (None, b.clone())])
            .expect("pure")
            .expect("runs");
        // Half a metre along the first pose's x, which its quarter turn points along y.
        let t = pose(&t);
        assert!(
            (t[0] - 0.1).abs() < 1e-12 && (t[1] - 0.7).abs() < 1e-12,
            "{t:?}"
        );
        let back = call(
            "pose_trans",
            vec![
                (
                    None,
                    call("pose_inv", vec![(None, a.clone())])
                        .expect("pure")
                        .expect("runs"),
                ),
                (None, Value::Pose(t)),
            ],
        )
        .expect("pure")
        .expect("runs");
        for (x, y) in pose(&back).iter().zip(&pose(&b)) {
            assert!((x - y).abs() < 1e-12);
        }
        let half = call(
            "interpolate_pose",
            vec![
                (None, Value::Pose([0.0; 6])),
                (None, b),
                (Some("alpha".into()), Value::Float(0.5)),
            ],
        )
        .expect("pure")
        .expect("runs");
        assert!((pose(&half)[0] - 0.25).abs() < 1e-12);
    }

    #[test]
    fn maths_lists_and_strings() {
        let run = |n: &str, args: Vec<Value>| {
            call(n, args.into_iter().map(|v| (None, v)).collect())
                .expect("pure")
                .expect("runs")
        };
        assert_eq!(
            run("norm", vec![Value::list_of(&[3.0, 4.0])]),
            Value::Float(5.0)
        );
        assert_eq!(run("floor", vec![Value::Float(-1.5)]), Value::Int(-2));
        assert_eq!(
            run(
                "binary_list_to_integer",
                vec![Value::List(vec![
                    Value::Bool(true),
                    Value::Bool(false),
                    Value::Bool(true)
                ])]
            ),
            Value::Int(5)
        );
        assert_eq!(
            run("to_num", vec![Value::Str(" 42 ".into())]),
            Value::Int(42)
        );
        assert_eq!(
            run("str_cat", vec![Value::Str("q=".into()), Value::Int(3)]),
            Value::Str("q=3".into())
        );
        assert!(
            call("sqrt", vec![(None, Value::Float(-1.0))])
                .expect("pure")
                .is_err()
        );
        assert!(call("movej", Vec::new()).is_none());
    }
}
