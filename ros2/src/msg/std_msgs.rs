use super::{RosMessage, TIME, Time};
use serde::{Deserialize, Serialize};

/// std_msgs/String (the robot description is one).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct StringMsg {
    pub data: String,
}

impl RosMessage for StringMsg {
    const PACKAGE: &'static str = "std_msgs";
    const NAME: &'static str = "String";
    const DEFINITION: &'static str = "string data\n";
    const DEPENDENCIES: &'static [(&'static str, &'static str)] = &[];
}

/// rosgraph_msgs/Clock: the time `use_sim_time` nodes run on.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Clock {
    pub clock: Time,
}

impl RosMessage for Clock {
    const PACKAGE: &'static str = "rosgraph_msgs";
    const NAME: &'static str = "Clock";
    const DEFINITION: &'static str = "builtin_interfaces/Time clock\n";
    const DEPENDENCIES: &'static [(&'static str, &'static str)] = &[TIME];
}

/// std_msgs/Bool.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Bool {
    pub data: bool,
}

impl RosMessage for Bool {
    const PACKAGE: &'static str = "std_msgs";
    const NAME: &'static str = "Bool";
    const DEFINITION: &'static str = "bool data\n";
    const DEPENDENCIES: &'static [(&'static str, &'static str)] = &[];
}
