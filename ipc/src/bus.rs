//! `Bus`: one iceoryx2 node plus typed publishers, subscribers, notifiers and
//! listeners for the topics of [`crate::topic`], all under one per-run prefix.
//!
//! The service variant is a type parameter: `ipc::Service` (shared memory
//! between processes) in flight and on the bench, `local::Service`
//! (process-local) for in-process tests.
//!
//! Every service has exactly one writer: each publish–subscribe service is
//! created with one publisher slot, each event service with one notifier
//! slot, and the output board has one writer. A second writer is refused by
//! iceoryx2 when it connects (`ExceedsMaxSupportedPublishers`), and a service
//! created by someone else with more slots is refused here
//! ([`BusError::Writers`]). A crashed writer's slot is freed by iceoryx2's
//! dead-node cleanup, which runs whenever a node is created or a service is
//! opened, so a restarted driver or plant connects again at once.
//!
//! [`Bus::open_at`] puts iceoryx2's files under a private root directory
//! instead of the shared default (`/tmp/iceoryx2/`), after checking that the
//! directory belongs to this user and that nobody else can write to it.
//!
//! ```
//! use iceoryx2::prelude::*;
//! use tunnel_ipc::{Bus, CommandSample, IMU_TOPIC, ImuSample, Zeroed};
//! let prefix = format!("doc-{}", std::process::id());
//! let bus = Bus::<local::Service>::open("doc", &prefix).unwrap();
//! let publisher = bus.publisher(&IMU_TOPIC).unwrap();
//! let subscriber = bus.subscriber(&IMU_TOPIC).unwrap();
//! let mut imu = ImuSample::zeroed();
//! imu.seq = 1;
//! publisher.send_copy(imu).unwrap();
//! assert_eq!(subscriber.receive().unwrap().unwrap().seq, 1);
//! // Outputs go on the output board: newest value wins, no allocation.
//! let mut board = bus.create_output_board(42).unwrap();
//! let reader = bus.open_output_board().unwrap();
//! let mut loan = board.loan().unwrap();
//! *loan.payloads().0 = CommandSample::hover(7, 0, [0, 0], 0);
//! board.publish(loan);
//! assert_eq!(reader.command().seq, 7);
//! // A second board on the same prefix is refused, naming its holder.
//! let err = bus.create_output_board(43).err().unwrap();
//! assert!(err.to_string().contains("doc (pid"), "{err}");
//! ```

use crate::names::{ServiceNameError, service_name};
use crate::topic::Topic;
use core::fmt::Debug;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

/// Why a bus operation failed; each names the service and iceoryx2's reason.
#[derive(Debug, thiserror::Error)]
pub enum BusError {
    /// The prefix or node name is not acceptable to iceoryx2.
    #[error(transparent)]
    Name(#[from] ServiceNameError),
    /// iceoryx2 rejected a node, service or port name.
    #[error("invalid name {name:?}: {detail}")]
    InvalidName {
        /// The rejected name.
        name: String,
        /// iceoryx2's reason.
        detail: String,
    },
    /// The node could not be created.
    #[error("cannot create iceoryx2 node {node:?}: {detail}")]
    Node {
        /// Node name.
        node: String,
        /// iceoryx2's reason.
        detail: String,
    },
    /// The service could not be opened or created (for example another
    /// process opened it with an incompatible sample type or version).
    #[error("cannot open or create service {service:?}: {detail}")]
    Service {
        /// Full service name.
        service: String,
        /// iceoryx2's reason.
        detail: String,
    },
    /// A service exists that allows more than one writer (someone else
    /// created it with other settings).
    #[error("service {service:?} allows {max} writers; it must allow exactly one")]
    Writers {
        /// Full service name.
        service: String,
        /// Writers the service allows.
        max: usize,
    },
    /// The private iceoryx2 root directory is unusable or not private.
    #[error("iceoryx2 root {path:?}: {detail}")]
    Root {
        /// The directory.
        path: String,
        /// What is wrong with it.
        detail: String,
    },
    /// The output board already existed when the executive tried to create
    /// it; `holders` names the processes attached to it.
    #[error(
        "output board {service:?} already exists (held by {holders}); another executive or an intruder owns it"
    )]
    BoardExists {
        /// Full service name.
        service: String,
        /// The nodes attached to it, as `name (pid N, alive|dead)`.
        holders: String,
    },
    /// A port (publisher, subscriber, notifier, listener) could not be created.
    #[error("cannot create {port} on service {service:?}: {detail}")]
    Port {
        /// Which kind of port.
        port: &'static str,
        /// Full service name.
        service: String,
        /// iceoryx2's reason.
        detail: String,
    },
}

/// An iceoryx2 node and the per-run service-name prefix.
pub struct Bus<S: Service> {
    node: Node<S>,
    prefix: String,
}

/// Writers of one service: exactly one (the driver or the plant).
pub const MAX_WRITERS: usize = 1;
/// Largest number of subscribers of one topic (executive, logger, monitors).
const MAX_SUBSCRIBERS: usize = 8;

impl<S: Service> Bus<S> {
    /// Creates the node `node_name`; every service opened through this bus is
    /// named `"{prefix}/{leaf}"`. Uses iceoryx2's built-in default
    /// configuration (no config-file lookup), and leaves SIGINT/SIGTERM to the
    /// process (iceoryx2 installs no signal handler).
    pub fn open(node_name: &str, prefix: &str) -> Result<Self, BusError> {
        Self::open_at(node_name, prefix, None)
    }

    /// As [`Bus::open`], with iceoryx2's root directory (its `global.root-path`:
    /// node and service files) at `root` when given. The directory is created
    /// (mode 0750) if missing; it must belong to this process's user and be
    /// writable by nobody else ([`BusError::Root`]).
    pub fn open_at(
        node_name: &str,
        prefix: &str,
        root: Option<&std::path::Path>,
    ) -> Result<Self, BusError> {
        // Validate the prefix before touching iceoryx2.
        service_name(prefix, "x")?;
        let mut config = Config::default();
        if let Some(root) = root {
            config
                .global
                .set_root_path(&crate::root::private_root(root)?);
        }
        let name = NodeName::new(node_name).map_err(|e| BusError::InvalidName {
            name: node_name.to_string(),
            detail: format!("{e:?}"),
        })?;
        let node = NodeBuilder::new()
            .name(&name)
            .config(&config)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<S>()
            .map_err(|e| {
                let root = config.global.root_path().to_string();
                let detail = match crate::root::unwritable(&root) {
                    Some(why) => format!("{e:?}; {why}"),
                    None => format!("{e:?}"),
                };
                BusError::Node {
                    node: node_name.to_string(),
                    detail,
                }
            })?;
        Ok(Self {
            node,
            prefix: prefix.to_string(),
        })
    }

    /// The per-run prefix.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// The underlying iceoryx2 node.
    pub fn node(&self) -> &Node<S> {
        &self.node
    }

    /// The full name and iceoryx2 service name of `leaf` under the prefix.
    pub(crate) fn service(&self, leaf: &str) -> Result<(String, ServiceName), BusError> {
        let full = service_name(&self.prefix, leaf)?;
        let sn = ServiceName::new(&full).map_err(|e| BusError::InvalidName {
            name: full.clone(),
            detail: format!("{e:?}"),
        })?;
        Ok((full, sn))
    }

    fn pubsub<T: Debug + ZeroCopySend + 'static>(
        &self,
        topic: &Topic<T>,
    ) -> Result<
        (
            String,
            iceoryx2::service::port_factory::publish_subscribe::PortFactory<S, T, ()>,
        ),
        BusError,
    > {
        let (full, sn) = self.service(topic.leaf)?;
        let factory = self
            .node
            .service_builder(&sn)
            .publish_subscribe::<T>()
            .history_size(topic.history)
            .subscriber_max_buffer_size(topic.buffer.max(topic.history))
            .max_publishers(MAX_WRITERS)
            .max_subscribers(MAX_SUBSCRIBERS)
            .open_or_create()
            .map_err(|e| BusError::Service {
                service: full.clone(),
                detail: format!("{e:?}"),
            })?;
        let max = factory.static_config().max_publishers();
        if max != MAX_WRITERS {
            return Err(BusError::Writers { service: full, max });
        }
        Ok((full, factory))
    }

    /// A publisher for `topic`.
    pub fn publisher<T: Debug + ZeroCopySend + 'static>(
        &self,
        topic: &Topic<T>,
    ) -> Result<Publisher<S, T, ()>, BusError> {
        let (full, factory) = self.pubsub(topic)?;
        factory
            .publisher_builder()
            .create()
            .map_err(|e| BusError::Port {
                port: "publisher",
                service: full,
                detail: format!("{e:?}"),
            })
    }

    /// A subscriber for `topic`, with the topic's queue size and history.
    pub fn subscriber<T: Debug + ZeroCopySend + 'static>(
        &self,
        topic: &Topic<T>,
    ) -> Result<Subscriber<S, T, ()>, BusError> {
        let (full, factory) = self.pubsub(topic)?;
        factory
            .subscriber_builder()
            .buffer_size(topic.buffer.max(topic.history))
            .history_request(topic.history)
            .create()
            .map_err(|e| BusError::Port {
                port: "subscriber",
                service: full,
                detail: format!("{e:?}"),
            })
    }

    fn event(
        &self,
        leaf: &str,
    ) -> Result<
        (
            String,
            iceoryx2::service::port_factory::event::PortFactory<S>,
        ),
        BusError,
    > {
        let (full, sn) = self.service(leaf)?;
        let factory = self
            .node
            .service_builder(&sn)
            .event()
            .max_notifiers(MAX_WRITERS)
            .open_or_create()
            .map_err(|e| BusError::Service {
                service: full.clone(),
                detail: format!("{e:?}"),
            })?;
        let max = factory.static_config().max_notifiers();
        if max != MAX_WRITERS {
            return Err(BusError::Writers { service: full, max });
        }
        Ok((full, factory))
    }

    /// A notifier on the event service `leaf` (named like the data it
    /// announces, e.g. [`crate::SCAN`]): the writer calls `notify()` after
    /// sending so waiting peers wake up.
    pub fn notifier(&self, leaf: &str) -> Result<Notifier<S>, BusError> {
        let (full, factory) = self.event(leaf)?;
        factory
            .notifier_builder()
            .create()
            .map_err(|e| BusError::Port {
                port: "notifier",
                service: full,
                detail: format!("{e:?}"),
            })
    }

    /// A listener on the event service `leaf`.
    pub fn listener(&self, leaf: &str) -> Result<Listener<S>, BusError> {
        let (full, factory) = self.event(leaf)?;
        factory
            .listener_builder()
            .create()
            .map_err(|e| BusError::Port {
                port: "listener",
                service: full,
                detail: format!("{e:?}"),
            })
    }
}
