//! Why a frame could not be built: every error of [`crate::Frame::new`].

/// Why a [`crate::Frame`] could not be built.
#[derive(Debug, thiserror::Error)]
pub enum FrameError {
    /// The configuration is invalid.
    #[error(transparent)]
    Config(#[from] crate::config::ConfigError),
    /// The CNN's weights could not be loaded.
    #[error("loading the yaw CNN")]
    Weights(#[from] Box<tunnel_models::weights::WeightsError>),
    /// The budget table could not be built.
    #[error("building the budget table")]
    Budget(#[from] tunnel_timing::BudgetAddError),
    /// The controller rejected its configuration.
    #[error("configuring the controller")]
    Control(#[from] tunnel_tasks::control::ControlConfigError),
}
