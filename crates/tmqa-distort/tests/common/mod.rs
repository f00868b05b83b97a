//! What the quantization tests share: the bit counts, and libdraco's own decoding of a mesh
//! encoded as the stimuli are.

use tmqa_distort::stimulus::draco_encode;
use tmqa_distort::QuantizationBits;
use tmqa_mesh::Mesh;

pub fn bits(b: u32) -> QuantizationBits {
    QuantizationBits::new(b).unwrap()
}

/// `mesh` encoded as a stimulus's Draco bitstream at `qp`/`qt`, decoded by libdraco.
pub fn libdraco_round_trip(mesh: &Mesh, qp: Option<u32>, qt: Option<u32>) -> tmqa_draco::PointMesh {
    let stream = draco_encode(mesh, qp.map(bits), qt.map(bits)).unwrap();
    tmqa_draco::decode(&stream, Default::default()).unwrap()
}
