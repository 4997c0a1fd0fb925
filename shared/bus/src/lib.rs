//! The one place where uavmp's planner processes meet their carriers: every message type
//! (`msg`), the binary codec of internal messages (`codec`), the key expressions (`keys`),
//! the zenoh carrier (`net`) and the same-host iceoryx2 carriers of trajectories (`local`)
//! and of edge tables (`graph`).
//! The stage libraries know nothing of this crate.
//! Protocol: docs/protocol.md.

pub mod codec;
pub mod graph;
pub mod keys;
pub mod local;
pub mod msg;
pub mod net;
pub mod process;

pub use codec::{CodecError, MAX_MESSAGE_BYTES, decode, encode};
pub use msg::{
    AssignDone, AssignJob, AssignReply, Event, FlownEdge, GraphDone, GraphJob, GraphReply, LegDone,
    LegJob, LegReply, StatusReply, SubmitReply, WireLeg, WireNode, error_json,
};
pub use net::{BusError, ZenohArgs, open_session};
