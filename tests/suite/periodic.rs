//! The periodic box (`boundary::Periodic`): wrapping lands in the half-open box, the minimum
//! image is the shortest, bad lengths and a range the box cannot hold are refused; and the
//! vector algebra under it (`geometry::Vector`): an outer product fills only the block of its
//! dimension of the 3 x 3 tensor, products and minima over the components.

use dpd_core::DpdError;
use dpd_core::geometry::{D2, D3, Vector};
use dpd_core::prelude::*;
use glam::{DVec2, DVec3};

#[test]
fn wrap_lands_in_half_open_box() {
    let b = Periodic::<D2>::cube(10.0).unwrap();
    for x in [-1e-17, -0.5, 10.0, 10.5, 35.2, -23.0] {
        let mut r = DVec2::new(x, 3.0);
        b.wrap(&mut r);
        assert!(b.contains(r), "{x} -> {r}");
    }
}

#[test]
fn minimum_image_is_shortest() {
    let b = Periodic::<D3>::new(DVec3::new(4.0, 5.0, 6.0)).unwrap();
    let (d, dv) = b.minimum_image(DVec3::new(3.5, -4.0, 2.9));
    assert_eq!(d, DVec3::new(-0.5, 1.0, 2.9));
    assert_eq!(dv, DVec3::ZERO);
}

#[test]
fn rejects_bad_lengths() {
    assert!(Periodic::<D2>::new(DVec2::new(1.0, 0.0)).is_err());
    assert!(Periodic::<D2>::new(DVec2::new(f64::NAN, 1.0)).is_err());
    let b = Periodic::<D2>::cube(1.5).unwrap();
    assert!(matches!(
        b.check_range(1.0),
        Err(DpdError::BoxTooSmall { axis: 0, .. })
    ));
}

#[test]
fn outer_product_fills_only_the_dim_block() {
    let mut t = [[0.0; 3]; 3];
    DVec2::add_outer(&mut t, DVec2::new(1.0, 2.0), DVec2::new(3.0, 4.0));
    assert_eq!(t, [[3.0, 4.0, 0.0], [6.0, 8.0, 0.0], [0.0, 0.0, 0.0]]);
    let v = DVec3::from_fn(|i| i as f64 + 1.0);
    assert_eq!(v.product(), 6.0);
    assert_eq!(v.min_element(), 1.0);
}
