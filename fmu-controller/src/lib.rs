//! `AerialManipulatorController`: the task-space tracking law of Garofalo, Beck, Ott,
//! eqs (3)–(22), as an FMI 2.0 co-simulation FMU. The law is pure math, testable without
//! FMI: [`reference`] (27)–(33), [`decoupling`] (3)–(7), [`com_control`] (10)–(13),
//! [`attitude`] (14)–(16), [`orientation`] (the end-effector error), [`law`] (17)–(22).

pub mod attitude;
pub mod com_control;
pub mod decoupling;
pub mod law;
pub mod orientation;
pub mod reference;
pub mod types;
