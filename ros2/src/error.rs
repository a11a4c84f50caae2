#[derive(Debug, thiserror::Error)]
pub enum Ros2Error {
    #[error("cannot join DDS domain {domain_id}: {reason}")]
    Join { domain_id: u16, reason: String },
    #[error("topic {topic}: {reason}")]
    Topic { topic: String, reason: String },
    #[error("topic {topic}: cannot publish: {reason}")]
    Publish { topic: String, reason: String },
    #[error("topic {topic}: a message that does not decode as {expected}: {reason}")]
    Decode {
        topic: String,
        expected: String,
        reason: String,
    },
    #[error("{topic}: cannot encode a {type_name} in CDR: {reason}")]
    Encode {
        topic: String,
        type_name: String,
        reason: String,
    },
    #[error("bag {path}: {reason}")]
    Bag { path: String, reason: String },
}
