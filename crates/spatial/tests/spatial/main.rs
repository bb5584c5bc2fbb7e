//! Integration tests of the spatial indices against brute force and parry3d.

mod api;
mod bvh_vs_brute;
mod deep;
mod meshes;
mod parry_oracle;
mod ray;
