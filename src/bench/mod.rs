//! The closed-loop bench: the simulator plant as a process of its own that
//! talks to the executive only through iceoryx2 samples, and the flight
//! record and report it keeps.

pub mod child;
pub mod flight;
pub mod local_frame;
pub mod nan;
pub mod plant_loop;
pub mod report;
