//! What the server sends, on the client's worker thread: its text messages (server info,
//! advertised channels, status), the subscriptions they lead to ([`Worker::subscribe_new`]:
//! by topic role, see `ClientOptions::subscribe`), and the binary message data, counted,
//! recorded when asked, decoded into [`LinkEvent`]s, and matched against pending operator
//! commands by their acknowledgements.

use super::*;

impl Worker {
    pub(super) fn on_text(
        &mut self,
        ws: &mut WebSocket<TcpStream>,
        session: &mut Session,
        text: &str,
        proto: &mut Option<String>,
    ) -> Result<(), String> {
        let msg = match ServerMessage::parse(text) {
            Ok(m) => m,
            Err(e) => {
                self.update(|s| {
                    s.malformed += 1;
                    s.last_error = Some(e.to_string());
                });
                return Ok(());
            }
        };
        match msg {
            ServerMessage::ServerInfo(info) => {
                session.can_publish = info.has(sitescan_core::link::Capability::ClientPublish);
                self.update(|s| {
                    s.state = LinkState::Connected;
                    s.server_name = Some(info.name.clone());
                });
                if session.can_publish {
                    let operator = ClientChannel {
                        id: 1,
                        topic: OPERATOR_TOPIC.into(),
                        encoding: "json".into(),
                        schema_name: OPERATOR_SCHEMA_NAME.into(),
                        schema: Some(OPERATOR_JSON_SCHEMA.into()),
                        schema_encoding: Some("jsonschema".into()),
                    };
                    let cmd_vel = ClientChannel {
                        id: 2,
                        topic: CMD_VEL_TOPIC.into(),
                        encoding: "cdr".into(),
                        schema_name: TWIST_SCHEMA_NAME.into(),
                        schema: Some(TWIST_ROS2MSG.into()),
                        schema_encoding: Some("ros2msg".into()),
                    };
                    let adv = ClientMessage::Advertise {
                        channels: vec![operator, cmd_vel],
                    };
                    Self::send(ws, Message::text(adv.to_json()))?;
                    session.operator_channel = Some(1);
                    session.cmd_vel_channel = Some(2);
                    // Everything pending goes out again on this connection.
                    for p in self.pending.values_mut() {
                        p.last_sent = None;
                    }
                }
                self.emit(LinkEvent::Connected {
                    server: info,
                    subprotocol: proto.take().unwrap_or_default(),
                });
            }
            ServerMessage::Advertise { channels } => {
                for c in channels {
                    session.channels.insert(c.id, c);
                }
                self.subscribe_new(ws, session)?;
            }
            ServerMessage::Unadvertise { channel_ids } => {
                for id in &channel_ids {
                    session.channels.remove(id);
                }
                session
                    .subs
                    .retain(|_, s| !channel_ids.contains(&s.channel.id));
            }
            ServerMessage::Status { level, message, .. } => {
                self.emit(LinkEvent::Status { level, message })
            }
            ServerMessage::RemoveStatus { .. } | ServerMessage::Other { .. } => {}
        }
        Ok(())
    }

    pub(super) fn wanted(&self, role: Option<Role>, topic: &str) -> bool {
        match self.options.subscribe {
            SubscribeTo::All => true,
            SubscribeTo::Roles => {
                let own =
                    topic.starts_with("/sitescan/") && !topic.starts_with("/sitescan/ground_truth");
                own || role.is_some_and(|r| r != Role::GroundTruth)
            }
        }
    }

    pub(super) fn subscribe_new(
        &mut self,
        ws: &mut WebSocket<TcpStream>,
        session: &mut Session,
    ) -> Result<(), String> {
        let mut all: Vec<&ServerChannel> = session.channels.values().collect();
        all.sort_by_key(|c| c.id);
        let roles = assign_roles(
            all.iter()
                .map(|c| (c.topic.as_str(), c.schema_name.as_str())),
            &[],
        );
        let subscribed: Vec<u64> = session.subs.values().map(|s| s.channel.id).collect();
        let mut new = Vec::new();
        for c in &all {
            let role = roles.role_of(&c.topic);
            if subscribed.contains(&c.id) || !self.wanted(role, &c.topic) {
                continue;
            }
            let id = session.next_sub;
            session.next_sub += 1;
            new.push(Subscription {
                id,
                channel_id: c.id,
            });
            if let Some(r) = self.recorder.as_mut()
                && let Err(e) = r.add_channel(c)
            {
                self.update(|s| s.last_error = Some(format!("recording: {e:#}")));
            }
            let kind = match c.encoding.as_str() {
                "cdr" | "ros1" => MessageKind::from_schema_name(&c.schema_name),
                _ => None,
            };
            session.subs.insert(
                id,
                SubInfo {
                    channel: (*c).clone(),
                    topic: Arc::from(c.topic.as_str()),
                    schema_name: Arc::from(c.schema_name.as_str()),
                    kind,
                    role,
                },
            );
        }
        let channels: Vec<ServerChannel> = all.iter().map(|c| (*c).clone()).collect();
        let mut topics: Vec<String> = session.subs.values().map(|s| s.topic.to_string()).collect();
        topics.sort();
        if !new.is_empty() {
            Self::send(
                ws,
                Message::text(ClientMessage::Subscribe { subscriptions: new }.to_json()),
            )?;
        }
        self.emit(LinkEvent::Channels {
            channels,
            subscribed: topics,
        });
        Ok(())
    }

    pub(super) fn on_binary(&mut self, session: &Session, data: &[u8]) {
        let received = Instant::now();
        let (sub_id, log_time_ns, payload) = match ServerBinary::decode(data) {
            Ok(ServerBinary::MessageData {
                subscription_id,
                log_time_ns,
                payload,
            }) => (subscription_id, log_time_ns, payload),
            Ok(ServerBinary::Time { .. } | ServerBinary::Other { .. }) => return,
            Err(e) => {
                self.update(|s| {
                    s.malformed += 1;
                    s.last_error = Some(e.to_string());
                });
                return;
            }
        };
        let Some(sub) = session.subs.get(&sub_id) else {
            // A message for a subscription of an earlier connection or never made: skipped.
            self.update(|s| s.malformed += 1);
            return;
        };
        if let Some(r) = self.recorder.as_mut()
            && let Err(e) = r.write(sub.channel.id, log_time_ns, payload)
        {
            self.update(|s| s.last_error = Some(format!("recording: {e:#}")));
        }
        let decoded = match (sub.kind, sub.channel.encoding.as_str()) {
            (Some(kind), enc) => {
                let enc = if enc == "cdr" {
                    MessageEncoding::Cdr
                } else {
                    MessageEncoding::Ros1
                };
                decode(kind, enc, payload)
                    .map(Payload::Ros)
                    .map_err(|e| e.to_string())
            }
            (None, "json") => serde_json::from_slice(payload)
                .map(Payload::Json)
                .map_err(|e| e.to_string()),
            (None, _) => Ok(Payload::Undecoded),
        };
        let now_s = self.started.elapsed().as_secs_f64();
        let wall_ns = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.as_nanos() as i128)
            .unwrap_or(0);
        let age_ms = (wall_ns - log_time_ns as i128) as f64 / 1e6;
        let topic = sub.topic.to_string();
        let schema = sub.schema_name.to_string();
        let ok = decoded.is_ok();
        self.update(|s| {
            let t = s.topics.entry(topic).or_default();
            t.schema_name = schema;
            t.count += 1;
            t.bytes += payload.len() as u64;
            t.first_received_s.get_or_insert(now_s);
            t.last_received_s = Some(now_s);
            if !ok {
                t.decode_errors += 1;
                s.malformed += 1;
            }
            if age_ms.abs() < 60_000.0 {
                s.latency_ms = Some(age_ms);
            }
        });
        let payload = match decoded {
            Ok(p) => p,
            Err(e) => {
                self.update(|s| s.last_error = Some(format!("{}: {e}", sub.topic)));
                return;
            }
        };
        if &*sub.topic == OPERATOR_ACK_TOPIC
            && let Payload::Json(v) = &payload
            && let Ok(ack) = serde_json::from_value::<OperatorAck>(v.clone())
            && let Some(p) = self.pending.remove(&ack.id)
        {
            let round_trip = received.duration_since(p.first_sent);
            self.update(|s| {
                s.acked += 1;
                s.ack_round_trip_ms = Some(round_trip.as_secs_f64() * 1e3);
                s.pending.retain(|id| *id != ack.id);
            });
            self.emit(LinkEvent::Ack { ack, round_trip });
        }
        self.emit(LinkEvent::Message(LinkMessage {
            topic: sub.topic.clone(),
            schema_name: sub.schema_name.clone(),
            role: sub.role,
            log_time: Time::from_log_time(log_time_ns),
            received,
            latency_ms: (age_ms.abs() < 60_000.0).then_some(age_ms),
            payload,
        }));
    }
}
