//! The controller's general-purpose registers, as a CB3 keeps them: 48 integer, 48 double and
//! 128 bit registers each way. Clients write the input registers over RTDE and programs read
//! them; programs write the output registers and RTDE streams them. RTDE names the bits 0-63
//! as two 32-bit words (`input_bit_registers0_to_31`, `..32_to_63`) and 64-127 one by one.

use twinpick_robot::rtde::Value;

pub const INT_REGISTERS: usize = 48;
pub const DOUBLE_REGISTERS: usize = 48;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bank {
    pub int: [i32; INT_REGISTERS],
    pub double: [f64; DOUBLE_REGISTERS],
    /// Bit registers 0-127, bit `k` of the word.
    pub bits: u128,
}

impl Default for Bank {
    fn default() -> Self {
        Bank {
            int: [0; INT_REGISTERS],
            double: [0.0; DOUBLE_REGISTERS],
            bits: 0,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Registers {
    pub input: Bank,
    pub output: Bank,
}

/// A register field's bank and what in it: `("input_int_register_", 3)` and the like.
enum Field {
    Int(usize),
    Double(usize),
    /// 32 bits from `first`.
    Word(u32),
    Bit(u32),
}

fn field(name: &str) -> Option<(bool, Field)> {
    let (input, rest) = if let Some(rest) = name.strip_prefix("input_") {
        (true, rest)
    } else {
        (false, name.strip_prefix("output_")?)
    };
    let index = |prefix: &str| rest.strip_prefix(prefix)?.parse::<usize>().ok();
    let f = if let Some(i) = index("int_register_").filter(|&i| i < INT_REGISTERS) {
        Field::Int(i)
    } else if let Some(i) = index("double_register_").filter(|&i| i < DOUBLE_REGISTERS) {
        Field::Double(i)
    } else if rest == "bit_registers0_to_31" {
        Field::Word(0)
    } else if rest == "bit_registers32_to_63" {
        Field::Word(32)
    } else if let Some(i) = index("bit_register_").filter(|&i| (64..128).contains(&i)) {
        Field::Bit(i as u32)
    } else {
        return None;
    };
    Some((input, f))
}

impl Registers {
    fn bank(&self, input: bool) -> &Bank {
        if input { &self.input } else { &self.output }
    }

    /// The value of a register field by its RTDE name; `None` for a name that is not one.
    pub fn read(&self, name: &str) -> Option<Value> {
        let (input, f) = field(name)?;
        let bank = self.bank(input);
        Some(match f {
            Field::Int(i) => Value::Int32(bank.int[i]),
            Field::Double(i) => Value::Double(bank.double[i]),
            Field::Word(first) => Value::Uint32((bank.bits >> first) as u32),
            Field::Bit(k) => Value::Bool(bank.bits >> k & 1 == 1),
        })
    }

    /// Sets an input register from an RTDE data package; false for a name that is not an
    /// input register or a value of another type than its field's.
    pub fn write_input(&mut self, name: &str, value: &Value) -> bool {
        let Some((true, f)) = field(name) else {
            return false;
        };
        let bank = &mut self.input;
        match (f, value) {
            (Field::Int(i), Value::Int32(v)) => bank.int[i] = *v,
            (Field::Double(i), Value::Double(v)) => bank.double[i] = *v,
            (Field::Word(first), Value::Uint32(v)) => {
                bank.bits &= !(u128::from(u32::MAX) << first);
                bank.bits |= u128::from(*v) << first;
            }
            (Field::Bit(k), Value::Bool(on)) => {
                bank.bits &= !(1 << k);
                bank.bits |= u128::from(*on) << k;
            }
            _ => return false,
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inputs_written_are_read_back_by_the_same_names() {
        let mut r = Registers::default();
        assert!(r.write_input("input_int_register_23", &Value::Int32(-7)));
        assert!(r.write_input("input_double_register_47", &Value::Double(0.25)));
        assert!(r.write_input("input_bit_registers32_to_63", &Value::Uint32(0x8000_0001)));
        assert!(r.write_input("input_bit_register_100", &Value::Bool(true)));
        assert_eq!(r.read("input_int_register_23"), Some(Value::Int32(-7)));
        assert_eq!(
            r.read("input_double_register_47"),
            Some(Value::Double(0.25))
        );
        assert_eq!(
            r.read("input_bit_registers32_to_63"),
            Some(Value::Uint32(0x8000_0001))
        );
        assert_eq!(r.read("input_bit_registers0_to_31"), Some(Value::Uint32(0)));
        assert_eq!(r.read("input_bit_register_100"), Some(Value::Bool(true)));
        assert_eq!(r.read("input_bit_register_101"), Some(Value::Bool(false)));
        // Outputs are the programs' to write.
        assert_eq!(r.read("output_int_register_23"), Some(Value::Int32(0)));
        assert!(!r.write_input("output_int_register_0", &Value::Int32(1)));
    }

    #[test]
    fn names_out_of_range_or_of_the_wrong_type_are_refused() {
        let mut r = Registers::default();
        assert!(r.read("input_int_register_48").is_none());
        assert!(r.read("input_bit_register_63").is_none());
        assert!(r.read("input_bit_register_128").is_none());
        assert!(r.read("speed_slider_fraction").is_none());
        assert!(!r.write_input("input_int_register_0", &Value::Double(1.0)));
        assert_eq!(r, Registers::default());
    }
}
