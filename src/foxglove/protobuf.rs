//! The well-known messages in Foxglove's protobuf encoding (MCAP schema encoding
//! `protobuf`, message encoding `protobuf`): each of servocell's message types maps
//! onto the Foxglove SDK's prost type of the same name (crate `foxglove`,
//! `foxglove::messages`), whose schema is the SDK's `FileDescriptorSet` of the
//! published `.proto` definition under the same schema name (`foxglove.SceneUpdate`,
//! …). The mapping is field by field; enumerations keep their published numbers.
//!
//! Protobuf carries `bytes` as bytes (JSON needs base64, a third more) and numbers in
//! 8 bytes instead of their decimal text, so a recording is smaller and faster to
//! write (README, "MCAP encodings").

use ::foxglove::messages as pb;
use ::foxglove::Encode;

use super::*;

/// A Foxglove well-known message servocell writes: its JSON form is its `Serialize`,
/// its protobuf form the SDK's type.
pub trait WellKnown: Serialize {
    /// Its schema name, `foxglove.<Name>` (the same in both encodings).
    const SCHEMA: &'static str;
    /// The SDK's type of the same schema.
    type Proto: Encode;
    /// The message as the SDK's type.
    fn to_proto(&self) -> Self::Proto;
}

/// The SDK's `FileDescriptorSet` of a well-known schema, by its exact name; `None` for
/// a name servocell does not write.
pub fn descriptor(name: &str) -> Option<std::borrow::Cow<'static, [u8]>> {
    fn of<T: WellKnown>() -> Option<std::borrow::Cow<'static, [u8]>> {
        <T::Proto as Encode>::get_schema().map(|s| s.data)
    }
    match name {
        FrameTransform::SCHEMA => of::<FrameTransform>(),
        PosesInFrame::SCHEMA => of::<PosesInFrame>(),
        CameraCalibration::SCHEMA => of::<CameraCalibration>(),
        CompressedImage::SCHEMA => of::<CompressedImage>(),
        ImageAnnotations::SCHEMA => of::<ImageAnnotations>(),
        SceneUpdate::SCHEMA => of::<SceneUpdate>(),
        _ => None,
    }
}

/// Encode `message` as protobuf into `out` (cleared first).
pub fn encode_into<T: WellKnown>(message: &T, out: &mut Vec<u8>) -> Result<(), String> {
    out.clear();
    message.to_proto().encode(out).map_err(|e| e.to_string())
}

/// A `foxglove.CompressedImage` with its bytes as they are (no base64).
pub fn compressed_image(
    timestamp: Timestamp,
    frame_id: &str,
    data: Vec<u8>,
    format: &str,
) -> pb::CompressedImage {
    pb::CompressedImage {
        timestamp: Some(timestamp.to_proto()),
        frame_id: frame_id.to_owned(),
        data: ::foxglove::bytes::Bytes::from(data),
        format: format.to_owned(),
    }
}

impl Timestamp {
    /// Foxglove's time (seconds in 32 bits: 136 years of simulated time).
    pub fn to_proto(self) -> pb::Timestamp {
        let sec = u32::try_from(self.sec).unwrap_or(u32::MAX);
        pb::Timestamp::new_checked(sec, self.nsec).unwrap_or_else(|| pb::Timestamp::new(sec, 0))
    }

    /// As a `foxglove.Duration` (an entity's lifetime).
    fn to_duration(self) -> pb::Duration {
        let sec = i32::try_from(self.sec).unwrap_or(i32::MAX);
        pb::Duration::new_checked(sec, self.nsec).unwrap_or_else(|| pb::Duration::new(sec, 0))
    }
}

impl Vector3 {
    fn to_proto(self) -> pb::Vector3 {
        pb::Vector3 {
            x: self.x,
            y: self.y,
            z: self.z,
        }
    }
}

impl Pose {
    fn to_proto(self) -> pb::Pose {
        let q = self.orientation;
        pb::Pose {
            position: Some(self.position.to_proto()),
            orientation: Some(pb::Quaternion {
                x: q.x,
                y: q.y,
                z: q.z,
                w: q.w,
            }),
        }
    }
}

impl Color {
    fn to_proto(self) -> pb::Color {
        pb::Color {
            r: self.r,
            g: self.g,
            b: self.b,
            a: self.a,
        }
    }
}

impl Point2 {
    fn to_proto(self) -> pb::Point2 {
        pb::Point2 {
            x: self.x,
            y: self.y,
        }
    }
}

fn metadata(pairs: &[KeyValuePair]) -> Vec<pb::KeyValuePair> {
    pairs
        .iter()
        .map(|p| pb::KeyValuePair {
            key: p.key.clone(),
            value: p.value.clone(),
        })
        .collect()
}

impl WellKnown for FrameTransform {
    const SCHEMA: &'static str = "foxglove.FrameTransform";
    type Proto = pb::FrameTransform;
    fn to_proto(&self) -> pb::FrameTransform {
        let q = self.rotation;
        pb::FrameTransform {
            timestamp: Some(self.timestamp.to_proto()),
            parent_frame_id: self.parent_frame_id.clone(),
            child_frame_id: self.child_frame_id.clone(),
            translation: Some(self.translation.to_proto()),
            rotation: Some(pb::Quaternion {
                x: q.x,
                y: q.y,
                z: q.z,
                w: q.w,
            }),
        }
    }
}

impl WellKnown for PosesInFrame {
    const SCHEMA: &'static str = "foxglove.PosesInFrame";
    type Proto = pb::PosesInFrame;
    fn to_proto(&self) -> pb::PosesInFrame {
        pb::PosesInFrame {
            timestamp: Some(self.timestamp.to_proto()),
            frame_id: self.frame_id.clone(),
            poses: self.poses.iter().map(|p| p.to_proto()).collect(),
        }
    }
}

impl WellKnown for CameraCalibration {
    const SCHEMA: &'static str = "foxglove.CameraCalibration";
    type Proto = pb::CameraCalibration;
    fn to_proto(&self) -> pb::CameraCalibration {
        pb::CameraCalibration {
            timestamp: Some(self.timestamp.to_proto()),
            frame_id: self.frame_id.clone(),
            width: self.width,
            height: self.height,
            distortion_model: self.distortion_model.clone(),
            d: self.d.clone(),
            k: self.k.to_vec(),
            r: self.r.to_vec(),
            p: self.p.to_vec(),
        }
    }
}

impl WellKnown for CompressedImage {
    const SCHEMA: &'static str = "foxglove.CompressedImage";
    type Proto = pb::CompressedImage;
    /// The JSON form holds the data in base64; decoded back to bytes here (an
    /// undecodable string gives empty data).
    fn to_proto(&self) -> pb::CompressedImage {
        compressed_image(
            self.timestamp,
            &self.frame_id,
            base64_decode(&self.data).unwrap_or_default(),
            &self.format,
        )
    }
}

impl CircleAnnotation {
    fn to_proto(&self) -> pb::CircleAnnotation {
        pb::CircleAnnotation {
            timestamp: Some(self.timestamp.to_proto()),
            position: Some(self.position.to_proto()),
            diameter: self.diameter,
            thickness: self.thickness,
            fill_color: Some(self.fill_color.to_proto()),
            outline_color: Some(self.outline_color.to_proto()),
            metadata: metadata(&self.metadata),
        }
    }
}

impl PointsAnnotation {
    fn to_proto(&self) -> pb::PointsAnnotation {
        pb::PointsAnnotation {
            timestamp: Some(self.timestamp.to_proto()),
            r#type: self.kind as i32,
            points: self.points.iter().map(|p| p.to_proto()).collect(),
            outline_color: Some(self.outline_color.to_proto()),
            outline_colors: self.outline_colors.iter().map(|c| c.to_proto()).collect(),
            fill_color: Some(self.fill_color.to_proto()),
            thickness: self.thickness,
            metadata: metadata(&self.metadata),
        }
    }
}

impl TextAnnotation {
    fn to_proto(&self) -> pb::TextAnnotation {
        pb::TextAnnotation {
            timestamp: Some(self.timestamp.to_proto()),
            position: Some(self.position.to_proto()),
            text: self.text.clone(),
            font_size: self.font_size,
            text_color: Some(self.text_color.to_proto()),
            background_color: Some(self.background_color.to_proto()),
            metadata: metadata(&self.metadata),
        }
    }
}

impl WellKnown for ImageAnnotations {
    const SCHEMA: &'static str = "foxglove.ImageAnnotations";
    type Proto = pb::ImageAnnotations;
    /// The SDK's schema has a message-level timestamp the JSON form leaves out: the
    /// first annotation's (none for an empty message).
    fn to_proto(&self) -> pb::ImageAnnotations {
        let first = self
            .circles
            .first()
            .map(|c| c.timestamp)
            .or_else(|| self.points.first().map(|p| p.timestamp))
            .or_else(|| self.texts.first().map(|t| t.timestamp));
        pb::ImageAnnotations {
            timestamp: first.map(Timestamp::to_proto),
            circles: self.circles.iter().map(|c| c.to_proto()).collect(),
            points: self.points.iter().map(|p| p.to_proto()).collect(),
            texts: self.texts.iter().map(|t| t.to_proto()).collect(),
            metadata: Vec::new(),
        }
    }
}

impl LinePrimitive {
    fn to_proto(&self) -> pb::LinePrimitive {
        pb::LinePrimitive {
            r#type: self.kind as i32,
            pose: Some(self.pose.to_proto()),
            thickness: self.thickness,
            scale_invariant: self.scale_invariant,
            points: self
                .points
                .iter()
                .map(|p| pb::Point3 {
                    x: p.x,
                    y: p.y,
                    z: p.z,
                })
                .collect(),
            color: Some(self.color.to_proto()),
            colors: self.colors.iter().map(|c| c.to_proto()).collect(),
            indices: self.indices.clone(),
        }
    }
}

impl SceneEntity {
    fn to_proto(&self) -> pb::SceneEntity {
        pb::SceneEntity {
            timestamp: Some(self.timestamp.to_proto()),
            frame_id: self.frame_id.clone(),
            id: self.id.clone(),
            lifetime: Some(self.lifetime.to_duration()),
            frame_locked: self.frame_locked,
            metadata: metadata(&self.metadata),
            arrows: Vec::new(),
            cubes: self
                .cubes
                .iter()
                .map(|c| pb::CubePrimitive {
                    pose: Some(c.pose.to_proto()),
                    size: Some(c.size.to_proto()),
                    color: Some(c.color.to_proto()),
                })
                .collect(),
            spheres: self
                .spheres
                .iter()
                .map(|s| pb::SpherePrimitive {
                    pose: Some(s.pose.to_proto()),
                    size: Some(s.size.to_proto()),
                    color: Some(s.color.to_proto()),
                })
                .collect(),
            cylinders: self
                .cylinders
                .iter()
                .map(|c| pb::CylinderPrimitive {
                    pose: Some(c.pose.to_proto()),
                    size: Some(c.size.to_proto()),
                    bottom_scale: c.bottom_scale,
                    top_scale: c.top_scale,
                    color: Some(c.color.to_proto()),
                })
                .collect(),
            lines: self.lines.iter().map(|l| l.to_proto()).collect(),
            triangles: Vec::new(),
            texts: Vec::new(),
            models: Vec::new(),
        }
    }
}

impl WellKnown for SceneUpdate {
    const SCHEMA: &'static str = "foxglove.SceneUpdate";
    type Proto = pb::SceneUpdate;
    fn to_proto(&self) -> pb::SceneUpdate {
        pb::SceneUpdate {
            deletions: self
                .deletions
                .iter()
                .map(|d| pb::SceneEntityDeletion {
                    timestamp: Some(d.timestamp.to_proto()),
                    r#type: d.kind as i32,
                    id: d.id.clone(),
                })
                .collect(),
            entities: self.entities.iter().map(|e| e.to_proto()).collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ::foxglove::Decode;

    #[test]
    fn every_schema_servocell_writes_has_its_descriptor_under_the_same_name() {
        for name in SCHEMA_NAMES {
            let d = descriptor(name).unwrap_or_else(|| panic!("{name}"));
            assert!(d.len() > 50, "{name}");
        }
        assert!(descriptor("foxglove.Log").is_none());
    }

    #[test]
    fn a_scene_round_trips_through_the_sdk_types() {
        let ts = Timestamp::from_nanos(1_500_000_000);
        let mut e = SceneEntity::new(ts, "target", "target");
        e.push_cylinder(&CylinderPrimitive {
            pose: Pose::at(&nalgebra::Point3::new(0.1, 0.2, 0.3)),
            size: Vector3 {
                x: 0.02,
                y: 0.02,
                z: 0.5,
            },
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: Color::rgba(1.0, 0.5, 0.0, 1.0),
        });
        e.lines.push(LinePrimitive {
            kind: LineType::LineList,
            pose: Pose::at(&nalgebra::Point3::origin()),
            thickness: 2.0,
            scale_invariant: true,
            points: vec![Point3 {
                x: 1.0,
                y: 2.0,
                z: 3.0,
            }],
            color: Color::TRANSPARENT,
            colors: Vec::new(),
            indices: vec![0, 0],
        });
        let scene = SceneUpdate {
            deletions: vec![SceneEntityDeletion {
                timestamp: ts,
                kind: DeletionType::All,
                id: String::new(),
            }],
            entities: vec![e],
        };
        let mut buf = Vec::new();
        encode_into(&scene, &mut buf).unwrap();
        let back = pb::SceneUpdate::decode(buf.as_slice()).unwrap();
        let ent = &back.entities[0];
        assert_eq!(ent.id, "target");
        assert_eq!(ent.timestamp, Some(pb::Timestamp::new(1, 500_000_000)));
        assert_eq!(ent.cylinders[0].size.unwrap().z, 0.5);
        assert_eq!(ent.cylinders[0].color.unwrap().g, 0.5);
        assert_eq!(ent.cylinders[0].pose.unwrap().position.unwrap().y, 0.2);
        assert_eq!(
            ent.lines[0].r#type,
            pb::line_primitive::Type::LineList as i32
        );
        assert_eq!(ent.lines[0].indices, vec![0, 0]);
        assert_eq!(
            back.deletions[0].r#type,
            pb::scene_entity_deletion::Type::All as i32
        );
    }

    #[test]
    fn annotation_kinds_keep_their_published_numbers() {
        let ts = Timestamp::from_nanos(0);
        for (kind, want) in [
            (PointsType::Points, pb::points_annotation::Type::Points),
            (PointsType::LineLoop, pb::points_annotation::Type::LineLoop),
            (
                PointsType::LineStrip,
                pb::points_annotation::Type::LineStrip,
            ),
            (PointsType::LineList, pb::points_annotation::Type::LineList),
        ] {
            let a = ImageAnnotations {
                points: vec![PointsAnnotation {
                    timestamp: ts,
                    kind,
                    points: vec![Point2 { x: 1.0, y: 2.0 }],
                    outline_color: Color::TRANSPARENT,
                    outline_colors: Vec::new(),
                    fill_color: Color::TRANSPARENT,
                    thickness: 1.0,
                    metadata: Vec::new(),
                }],
                ..Default::default()
            };
            let mut buf = Vec::new();
            encode_into(&a, &mut buf).unwrap();
            let back = pb::ImageAnnotations::decode(buf.as_slice()).unwrap();
            assert_eq!(back.points[0].r#type, want as i32);
            assert_eq!(back.points[0].points[0].y, 2.0);
        }
        for (kind, want) in [
            (LineType::LineStrip, pb::line_primitive::Type::LineStrip),
            (LineType::LineLoop, pb::line_primitive::Type::LineLoop),
            (LineType::LineList, pb::line_primitive::Type::LineList),
        ] {
            assert_eq!(kind as i32, want as i32);
        }
        assert_eq!(
            DeletionType::MatchingId as i32,
            pb::scene_entity_deletion::Type::MatchingId as i32
        );
    }

    #[test]
    fn an_image_keeps_its_bytes_and_its_time() {
        let png = vec![137u8, 80, 78, 71, 0, 255];
        let ts = Timestamp::from_nanos(3_000_000_001);
        let typed = CompressedImage {
            timestamp: ts,
            frame_id: "camera_optical".into(),
            data: base64_encode(&png),
            format: "png".into(),
        };
        let mut buf = Vec::new();
        encode_into(&typed, &mut buf).unwrap();
        let back = pb::CompressedImage::decode(buf.as_slice()).unwrap();
        assert_eq!(back.data.as_ref(), png.as_slice());
        assert_eq!(back.timestamp, Some(pb::Timestamp::new(3, 1)));
        assert_eq!(back, compressed_image(ts, "camera_optical", png, "png"));
    }
}
