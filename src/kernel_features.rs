//! The features a trace kernel can be specialised on: the one list from which the build (which
//! checks that shaders/lib/features.wgsl declares exactly these `override` constants), the
//! selection of a kernel for a scene and its settings (`render::kernel_for`), and the tests all
//! derive.
//!
//! Why: llvmpipe executes both sides of every branch its lanes disagree on, and carries the
//! code (and the registers) of every feature even where no lane needs it, so a Lambertian
//! scene paid for glass, layers and anisotropy. A kernel compiled with a feature's constant
//! set to false has that code removed by the driver's compiler. Each feature is a gate in
//! front of runtime tests the full kernel makes anyway, so a specialised kernel takes the
//! same path as the full one through the code it keeps: the image is bit-identical where the
//! code is the same.
//!
//! This file is also compiled by build.rs, so it uses nothing but `core`.

/// One feature: the WGSL `override` constant that gates it and what it covers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Feature {
    /// Bit in a [`FeatureSet`].
    pub bit: u32,
    /// The `override NAME: bool = true;` in shaders/lib/features.wgsl.
    pub wgsl: &'static str,
    /// Short name for messages and `bounce info`.
    pub name: &'static str,
}

macro_rules! features {
    ($($ident:ident = $bit:literal, $wgsl:literal, $name:literal;)*) => {
        $(pub const $ident: Feature = Feature { bit: $bit, wgsl: $wgsl, name: $name };)*
        /// Every feature, in bit order.
        pub const ALL: &[Feature] = &[$($ident),*];
    };
}

features! {
    // Texture lookups and COLOR_0 (any material texture or vertex colours).
    TEXTURES = 0, "FEATURE_TEXTURES", "textures";
    // The alpha test in traversal (any MASK or BLEND triangle that can cut).
    ALPHA_TEST = 1, "FEATURE_ALPHA_TEST", "alpha-test";
    // The GGX lobes of the metal and the dielectric layer (any material not Lambertian).
    GLOSSY = 2, "FEATURE_GLOSSY", "glossy";
    // KHR_materials_transmission and _volume: the dielectric interface and absorption.
    TRANSMISSION = 3, "FEATURE_TRANSMISSION", "transmission";
    // KHR_materials_clearcoat.
    CLEARCOAT = 4, "FEATURE_CLEARCOAT", "clearcoat";
    // KHR_materials_sheen.
    SHEEN = 5, "FEATURE_SHEEN", "sheen";
    // KHR_materials_anisotropy.
    ANISOTROPY = 6, "FEATURE_ANISOTROPY", "anisotropy";
    // KHR_materials_unlit.
    UNLIT = 7, "FEATURE_UNLIT", "unlit";
    // Emissive triangles: area lights, found by light and by BSDF sampling.
    AREA_LIGHTS = 8, "FEATURE_AREA_LIGHTS", "area-lights";
    // KHR_lights_punctual point, spot and directional lights.
    PUNCTUAL_LIGHTS = 9, "FEATURE_PUNCTUAL_LIGHTS", "punctual-lights";
    // An environment map (lookups and importance sampling).
    ENVIRONMENT_MAP = 10, "FEATURE_ENVIRONMENT_MAP", "environment-map";
    // First-hit AOVs (albedo, normal, depth).
    AOVS = 11, "FEATURE_AOVS", "aovs";
    // Adaptive sampling: the per-pixel active mask.
    ADAPTIVE = 12, "FEATURE_ADAPTIVE", "adaptive";
    // The Owen-scrambled Sobol sampler.
    SOBOL = 13, "FEATURE_SOBOL", "sobol";
    // The independent PCG sampler.
    INDEPENDENT = 14, "FEATURE_INDEPENDENT", "independent";
    // Two-level scenes (instanced meshes): instance leaves and transforms.
    INSTANCES = 15, "FEATURE_INSTANCES", "instances";
    // KHR_materials_diffuse_transmission: the diffuse base's transmitted lobe.
    DIFFUSE_TRANSMISSION = 16, "FEATURE_DIFFUSE_TRANSMISSION", "diffuse-transmission";
    // Smooth thin-walled transmission: passes through the surface, for shadow rays too.
    PASS_THROUGH = 17, "FEATURE_PASS_THROUGH", "pass-through";
    // KHR_materials_iridescence: the thin-film Fresnel.
    IRIDESCENCE = 18, "FEATURE_IRIDESCENCE", "iridescence";
    // KHR_materials_dispersion: a path through a dispersive volume follows one colour channel.
    DISPERSION = 19, "FEATURE_DISPERSION", "dispersion";
}

/// A set of features, as bits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct FeatureSet(pub u32);

impl FeatureSet {
    pub const EMPTY: FeatureSet = FeatureSet(0);

    /// Every feature: the full kernel, which decides everything at run time.
    pub fn all() -> FeatureSet {
        let mut set = FeatureSet::EMPTY;
        let mut i = 0;
        while i < ALL.len() {
            set.0 |= 1 << ALL[i].bit;
            i += 1;
        }
        set
    }

    pub fn contains(self, feature: Feature) -> bool {
        self.0 & (1 << feature.bit) != 0
    }

    /// This set with `feature` added when `on`.
    pub fn with(self, feature: Feature, on: bool) -> FeatureSet {
        if on {
            FeatureSet(self.0 | 1 << feature.bit)
        } else {
            self
        }
    }

    /// The features in either set.
    pub fn union(self, other: FeatureSet) -> FeatureSet {
        FeatureSet(self.0 | other.0)
    }

    /// The features in both sets.
    pub fn intersection(self, other: FeatureSet) -> FeatureSet {
        FeatureSet(self.0 & other.0)
    }

    /// The features in this set and not in `other`.
    pub fn without(self, other: FeatureSet) -> FeatureSet {
        FeatureSet(self.0 & !other.0)
    }

    /// The features in this set, in bit order.
    pub fn iter(self) -> impl Iterator<Item = Feature> {
        ALL.iter().copied().filter(move |f| self.contains(*f))
    }

    /// The `override` constants that compile this set: every feature, true or false.
    pub fn overrides(self) -> impl Iterator<Item = (&'static str, f64)> {
        ALL.iter()
            .map(move |f| (f.wgsl, if self.contains(*f) { 1.0 } else { 0.0 }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_operations_combine_features() {
        let a = FeatureSet::EMPTY.with(TEXTURES, true).with(GLOSSY, true);
        let b = FeatureSet::EMPTY.with(GLOSSY, true).with(SHEEN, true);
        let names = |s: FeatureSet| s.iter().map(|f| f.name).collect::<Vec<_>>();
        assert_eq!(names(a.union(b)), names(a.with(SHEEN, true)));
        assert_eq!(a.intersection(b), FeatureSet::EMPTY.with(GLOSSY, true));
        assert_eq!(a.without(b), FeatureSet::EMPTY.with(TEXTURES, true));
        assert_eq!(
            FeatureSet::all().without(FeatureSet::all()),
            FeatureSet::EMPTY
        );
    }
}
