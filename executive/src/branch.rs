//! The branch in force for the junctions ahead: `[junction] branch` until a
//! mission planner's command on the `branch` service replaces it
//! ([`tunnel_ipc::BranchSample`]), and its code on the bus.
//!
//! ```
//! use tunnel_executive::branch::{code_of, of_code};
//! use tunnel_ipc::BranchCode;
//! use tunnel_tasks::junction::Branch;
//! assert_eq!(of_code(BranchCode::Left), Branch::Left);
//! assert_eq!(code_of(Branch::Right), BranchCode::Right);
//! ```

use tunnel_ipc::BranchCode;
use tunnel_tasks::junction::Branch;

/// The branch a code on the bus names.
pub const fn of_code(code: BranchCode) -> Branch {
    match code {
        BranchCode::Straight => Branch::Straight,
        BranchCode::Left => Branch::Left,
        BranchCode::Right => Branch::Right,
    }
}

/// The code of a branch on the bus.
pub const fn code_of(branch: Branch) -> BranchCode {
    match branch {
        Branch::Straight => BranchCode::Straight,
        Branch::Left => BranchCode::Left,
        Branch::Right => BranchCode::Right,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_branch_round_trips_through_its_code() {
        for b in [Branch::Straight, Branch::Left, Branch::Right] {
            assert_eq!(of_code(code_of(b)), b);
        }
    }
}
