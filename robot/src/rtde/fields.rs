//! RTDE field types and values, the output names a CB3 controller knows with their types, and
//! recipes: a setup's fields in order, which data packages are packed by.

use super::{Command, RtdeError};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldType {
    Bool,
    Uint8,
    Uint32,
    Int32,
    Uint64,
    Double,
    Vector3d,
    Vector6d,
    Vector6Int32,
    Vector6Uint32,
}

impl FieldType {
    pub const ALL: [FieldType; 10] = [
        FieldType::Bool,
        FieldType::Uint8,
        FieldType::Uint32,
        FieldType::Int32,
        FieldType::Uint64,
        FieldType::Double,
        FieldType::Vector3d,
        FieldType::Vector6d,
        FieldType::Vector6Int32,
        FieldType::Vector6Uint32,
    ];

    /// The name a setup reply gives it.
    pub fn name(self) -> &'static str {
        match self {
            FieldType::Bool => "BOOL",
            FieldType::Uint8 => "UINT8",
            FieldType::Uint32 => "UINT32",
            FieldType::Int32 => "INT32",
            FieldType::Uint64 => "UINT64",
            FieldType::Double => "DOUBLE",
            FieldType::Vector3d => "VECTOR3D",
            FieldType::Vector6d => "VECTOR6D",
            FieldType::Vector6Int32 => "VECTOR6INT32",
            FieldType::Vector6Uint32 => "VECTOR6UINT32",
        }
    }

    pub fn from_name(name: &str) -> Option<FieldType> {
        FieldType::ALL.into_iter().find(|t| t.name() == name)
    }

    /// Bytes it takes in a data package.
    pub fn size(self) -> usize {
        match self {
            FieldType::Bool | FieldType::Uint8 => 1,
            FieldType::Uint32 | FieldType::Int32 => 4,
            FieldType::Uint64 | FieldType::Double => 8,
            FieldType::Vector3d => 24,
            FieldType::Vector6d => 48,
            FieldType::Vector6Int32 | FieldType::Vector6Uint32 => 24,
        }
    }
}

/// One field's value.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Bool(bool),
    Uint8(u8),
    Uint32(u32),
    Int32(i32),
    Uint64(u64),
    Double(f64),
    Vector3d([f64; 3]),
    Vector6d([f64; 6]),
    Vector6Int32([i32; 6]),
    Vector6Uint32([u32; 6]),
}

impl Value {
    pub fn field_type(&self) -> FieldType {
        match self {
            Value::Bool(_) => FieldType::Bool,
            Value::Uint8(_) => FieldType::Uint8,
            Value::Uint32(_) => FieldType::Uint32,
            Value::Int32(_) => FieldType::Int32,
            Value::Uint64(_) => FieldType::Uint64,
            Value::Double(_) => FieldType::Double,
            Value::Vector3d(_) => FieldType::Vector3d,
            Value::Vector6d(_) => FieldType::Vector6d,
            Value::Vector6Int32(_) => FieldType::Vector6Int32,
            Value::Vector6Uint32(_) => FieldType::Vector6Uint32,
        }
    }

    fn write(&self, out: &mut Vec<u8>) {
        match self {
            Value::Bool(b) => out.push(u8::from(*b)),
            Value::Uint8(v) => out.push(*v),
            Value::Uint32(v) => out.extend_from_slice(&v.to_be_bytes()),
            Value::Int32(v) => out.extend_from_slice(&v.to_be_bytes()),
            Value::Uint64(v) => out.extend_from_slice(&v.to_be_bytes()),
            Value::Double(v) => out.extend_from_slice(&v.to_be_bytes()),
            Value::Vector3d(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_be_bytes())),
            Value::Vector6d(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_be_bytes())),
            Value::Vector6Int32(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_be_bytes())),
            Value::Vector6Uint32(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_be_bytes())),
        }
    }

    /// `t`'s value from exactly `t.size()` bytes.
    fn read(t: FieldType, b: &[u8]) -> Value {
        let w4 = |k: usize| [b[k], b[k + 1], b[k + 2], b[k + 3]];
        let w8 = |k: usize| {
            [
                b[k],
                b[k + 1],
                b[k + 2],
                b[k + 3],
                b[k + 4],
                b[k + 5],
                b[k + 6],
                b[k + 7],
            ]
        };
        match t {
            FieldType::Bool => Value::Bool(b[0] != 0),
            FieldType::Uint8 => Value::Uint8(b[0]),
            FieldType::Uint32 => Value::Uint32(u32::from_be_bytes(w4(0))),
            FieldType::Int32 => Value::Int32(i32::from_be_bytes(w4(0))),
            FieldType::Uint64 => Value::Uint64(u64::from_be_bytes(w8(0))),
            FieldType::Double => Value::Double(f64::from_be_bytes(w8(0))),
            FieldType::Vector3d => {
                Value::Vector3d(std::array::from_fn(|i| f64::from_be_bytes(w8(8 * i))))
            }
            FieldType::Vector6d => {
                Value::Vector6d(std::array::from_fn(|i| f64::from_be_bytes(w8(8 * i))))
            }
            FieldType::Vector6Int32 => {
                Value::Vector6Int32(std::array::from_fn(|i| i32::from_be_bytes(w4(4 * i))))
            }
            FieldType::Vector6Uint32 => {
                Value::Vector6Uint32(std::array::from_fn(|i| u32::from_be_bytes(w4(4 * i))))
            }
        }
    }
}

/// The type of an output a CB3 controller streams, by its name (URCL's table); `None` for a
/// name it would answer `NOT_FOUND`.
pub fn output_type(name: &str) -> Option<FieldType> {
    use FieldType::*;
    let indexed = |prefix: &str, max: u32| {
        name.strip_prefix(prefix)
            .and_then(|n| n.parse::<u32>().ok())
            .is_some_and(|n| n <= max)
    };
    if indexed("output_int_register_", 47) || indexed("input_int_register_", 47) {
        return Some(Int32);
    }
    if indexed("output_double_register_", 47) || indexed("input_double_register_", 47) {
        return Some(Double);
    }
    for prefix in ["input_bit_register_", "output_bit_register_"] {
        if indexed(prefix, 127)
            && name
                .strip_prefix(prefix)
                .and_then(|n| n.parse::<u32>().ok())
                .is_some_and(|n| n >= 64)
        {
            return Some(Bool);
        }
    }
    Some(match name {
        "timestamp"
        | "speed_scaling"
        | "target_speed_fraction"
        | "actual_momentum"
        | "actual_main_voltage"
        | "actual_robot_voltage"
        | "actual_robot_current"
        | "actual_execution_time"
        | "standard_analog_input0"
        | "standard_analog_input1"
        | "standard_analog_output0"
        | "standard_analog_output1"
        | "payload" => Double,
        "target_q"
        | "target_qd"
        | "target_qdd"
        | "target_current"
        | "target_moment"
        | "actual_q"
        | "actual_qd"
        | "actual_current"
        | "joint_control_output"
        | "actual_TCP_pose"
        | "actual_TCP_speed"
        | "actual_TCP_force"
        | "target_TCP_pose"
        | "target_TCP_speed"
        | "joint_temperatures"
        | "actual_joint_voltage"
        | "ft_raw_wrench"
        | "payload_inertia"
        | "external_force_torque" => Vector6d,
        "actual_digital_input_bits" | "actual_digital_output_bits" => Uint64,
        "robot_mode" | "safety_mode" | "safety_status" => Int32,
        "joint_mode" => Vector6Int32,
        "actual_tool_accelerometer" | "payload_cog" | "elbow_position" | "elbow_velocity" => {
            Vector3d
        }
        "runtime_state"
        | "robot_status_bits"
        | "safety_status_bits"
        | "output_bit_registers0_to_31"
        | "output_bit_registers32_to_63"
        | "input_bit_registers0_to_31"
        | "input_bit_registers32_to_63"
        | "speed_slider_mask" => Uint32,
        "standard_digital_output" | "standard_digital_output_mask" => Uint8,
        _ => return None,
    })
}

/// A setup's fields in order: what a data package under its id holds.
#[derive(Debug, Clone, PartialEq)]
pub struct Recipe {
    pub id: u8,
    pub names: Vec<String>,
    pub types: Vec<FieldType>,
}

impl Recipe {
    /// From the names a client asked for and the type names the controller answered; a
    /// `NOT_FOUND` or `IN_USE` is refused with the name it answers.
    pub fn from_reply(id: u8, names: &[String], types: &[String]) -> Result<Recipe, RtdeError> {
        let bad = |reason: String| RtdeError::Payload {
            command: Command::SetupOutputs,
            reason,
        };
        if names.len() != types.len() {
            return Err(bad(format!(
                "{} names asked for, {} types answered",
                names.len(),
                types.len()
            )));
        }
        let types = names
            .iter()
            .zip(types)
            .map(|(n, t)| {
                FieldType::from_name(t).ok_or_else(|| match t.as_str() {
                    "NOT_FOUND" => bad(format!("the controller has no field {n:?}")),
                    "IN_USE" => bad(format!("{n:?} is in use by another client")),
                    other => bad(format!("{n:?}: unknown type {other:?}")),
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Recipe {
            id,
            names: names.to_vec(),
            types,
        })
    }

    /// Bytes of one data package's fields (the recipe id left out).
    pub fn size(&self) -> usize {
        self.types.iter().map(|t| t.size()).sum()
    }

    /// The fields of a data package's payload (after its recipe id).
    pub fn unpack(&self, payload: &[u8]) -> Result<Vec<Value>, RtdeError> {
        if payload.len() != self.size() {
            return Err(RtdeError::Payload {
                command: Command::DataPackage,
                reason: format!(
                    "recipe {} packs {} bytes, the package holds {}",
                    self.id,
                    self.size(),
                    payload.len()
                ),
            });
        }
        let mut at = 0;
        Ok(self
            .types
            .iter()
            .map(|&t| {
                let v = Value::read(t, &payload[at..at + t.size()]);
                at += t.size();
                v
            })
            .collect())
    }

    /// `values` packed in recipe order; each must be of its field's type.
    pub fn pack(&self, values: &[Value]) -> Result<Vec<u8>, RtdeError> {
        let bad = |reason: String| RtdeError::Payload {
            command: Command::DataPackage,
            reason,
        };
        if values.len() != self.types.len() {
            return Err(bad(format!(
                "{} values for {} fields",
                values.len(),
                self.types.len()
            )));
        }
        let mut out = Vec::with_capacity(self.size());
        for ((v, &t), name) in values.iter().zip(&self.types).zip(&self.names) {
            if v.field_type() != t {
                return Err(bad(format!(
                    "{name}: a {} value for a {} field",
                    v.field_type().name(),
                    t.name()
                )));
            }
            v.write(&mut out);
        }
        Ok(out)
    }
}
