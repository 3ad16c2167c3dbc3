//! Reach-and-grasp planning (the paper's Table II): CHOMP with Adam over 30 waypoints of the
//! arm, the NGDF as the goal cost, as docs/planner.md reads the original code. Pure maths: no files,
//! no MuJoCo. The robot's collision spheres come in as data (`sim::arm::collision_spheres`
//! reads them off mjcf/panda.xml), the object as a signed distance grid at a pose.
//!
//! - [`trajectory`]: the waypoints between a fixed start and end anchor, the smoothstep start.
//! - [`smooth`]: the smoothness cost, `A` and its inverse.
//! - [`obstacle`]: spheres against the object's distance grid, CHOMP's functional gradient.
//! - [`goal`]: the field's distance at the last hand pose, into joint space.
//! - [`limits`]: soft joint limits and the smooth limit pass.
//! - [`options`]: every setting of the planner, checked.
//! - [`chomp`]: the optimiser (CHOMP-Adam, or plain covariant steps) and its initialisation.
//! - [`goalset`]: the goal-set baselines: goals by IK with a standoff, O1's choice, the
//!   goal-set step.

pub mod chomp;
pub mod goal;
pub mod goalset;
pub mod limits;
pub mod obstacle;
pub mod options;
pub mod smooth;
pub mod trajectory;

pub use chomp::{InitialGuess, IterationRecord, Plan, PlanningScene, SeedEnd, plan_with_field};
pub use obstacle::{ObjectSdf, ObstacleOptions};
pub use options::{ObstacleSchedule, Optimizer, PlannerOptions};
pub use trajectory::Trajectory;
