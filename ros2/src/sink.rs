use crate::Ros2Error;
use crate::msg::{RosMessage, Time};
use crate::topics::Topic;

/// Where messages go: a live DDS domain ([`crate::Participant`]) or a bag
/// ([`crate::Bag`]). `stamp` is the time the message is logged at (a bag's log time).
pub trait Sink {
    fn write<M: RosMessage + Send + 'static>(
        &mut self,
        topic: &Topic,
        stamp: Time,
        message: M,
    ) -> Result<(), Ros2Error>;
}
