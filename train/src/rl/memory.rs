//! The policy memory between [`PolicyState`] (batched tensors) and [`BlockMemory`] (one
//! env's, stored once per fragment).

use super::fragment::BlockMemory;
use crate::model::recurrent::BlockState;
use crate::model::PolicyState;
use anyhow::{bail, Result};
use tch::{Device, Kind, Tensor};

/// Batch element `i` of `state`, as stored in a fragment (f32, whatever the state's kind).
pub fn capture(state: &PolicyState, i: usize) -> Result<Vec<BlockMemory>> {
    state
        .blocks
        .iter()
        .map(|b| {
            let row = |t: &Tensor, kind: Kind| {
                t.get(i as i64)
                    .to_kind(kind)
                    .to_device(Device::Cpu)
                    .reshape([-1])
            };
            Ok(BlockMemory {
                k: Vec::try_from(row(&b.k, Kind::Float))?,
                v: Vec::try_from(row(&b.v, Kind::Float))?,
                valid: Vec::try_from(row(&b.valid, Kind::Uint8))?,
            })
        })
        .collect()
}

/// The (M, H) of a state's memory.
pub fn shape(state: &PolicyState) -> (usize, usize) {
    let s = state.blocks[0].k.size();
    (s[1] as usize, s[2] as usize)
}

/// A batched state from stored memories (one per batch element, all of shape `(m, h)`).
pub fn stack(
    mems: &[&[BlockMemory]],
    (m, h): (usize, usize),
    device: Device,
    kind: Kind,
) -> Result<PolicyState> {
    let Some(first) = mems.first() else {
        bail!("no memories to stack")
    };
    let blocks = first.len();
    if mems.iter().any(|x| x.len() != blocks) {
        bail!("memories with different block counts");
    }
    let b = mems.len() as i64;
    let (mi, hi) = (m as i64, h as i64);
    let mut out = Vec::with_capacity(blocks);
    for j in 0..blocks {
        let mut k = Vec::with_capacity(mems.len() * m * h);
        let mut v = Vec::with_capacity(mems.len() * m * h);
        let mut valid = Vec::with_capacity(mems.len() * m);
        for x in mems {
            let bm = &x[j];
            if bm.k.len() != m * h || bm.v.len() != m * h || bm.valid.len() != m {
                bail!("memory block {j}: expected {m}×{h}");
            }
            k.extend_from_slice(&bm.k);
            v.extend_from_slice(&bm.v);
            valid.extend(bm.valid.iter().map(|&x| x != 0));
        }
        out.push(BlockState {
            k: Tensor::from_slice(&k)
                .view([b, mi, hi])
                .to_kind(kind)
                .to_device(device),
            v: Tensor::from_slice(&v)
                .view([b, mi, hi])
                .to_kind(kind)
                .to_device(device),
            valid: Tensor::from_slice(&valid).view([b, mi]).to_device(device),
        });
    }
    Ok(PolicyState { blocks: out })
}
