//! The five feature maps of a batch of patches, as the feature graph returns them.

use crate::contract::FEATURE_OUTPUTS;

/// One feature tap for `count` patches, NCHW float32.
#[derive(Debug, Clone, PartialEq)]
pub struct Layer {
    pub shape: [usize; 4],
    pub data: Vec<f32>,
}

/// Feature maps f0..f4 of `count` patches, in patch order.
#[derive(Debug, Clone, PartialEq)]
pub struct Features {
    pub count: usize,
    pub layers: Vec<Layer>,
}

impl Features {
    /// Concatenates per-chunk results along the batch axis, in chunk order.
    pub fn concat(chunks: Vec<Features>) -> Features {
        let mut chunks = chunks.into_iter();
        let Some(mut all) = chunks.next() else {
            return Features {
                count: 0,
                layers: Vec::new(),
            };
        };
        for chunk in chunks {
            all.count += chunk.count;
            for (layer, part) in all.layers.iter_mut().zip(chunk.layers) {
                layer.shape[0] += part.shape[0];
                layer.data.extend_from_slice(&part.data);
            }
        }
        all
    }

    /// Patches `start..start + len`, for feeding a chunk to the head.
    pub fn slice(&self, start: usize, len: usize) -> Features {
        let layers = self
            .layers
            .iter()
            .map(|layer| {
                let per = layer.data.len() / self.count.max(1);
                let mut shape = layer.shape;
                shape[0] = len;
                Layer {
                    shape,
                    data: layer.data[start * per..(start + len) * per].to_vec(),
                }
            })
            .collect();
        Features { count: len, layers }
    }

    /// Largest absolute element difference, for backend parity checks.
    pub fn max_abs_diff(&self, other: &Features) -> f32 {
        assert_eq!(self.layers.len(), FEATURE_OUTPUTS.len());
        self.layers
            .iter()
            .zip(&other.layers)
            .flat_map(|(a, b)| a.data.iter().zip(&b.data).map(|(x, y)| (x - y).abs()))
            .fold(0.0, f32::max)
    }
}
