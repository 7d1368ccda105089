//! The features a trace kernel can be compiled without (src/kernel_features.rs is the list;
//! the build checks that this file declares exactly those constants). Each is true by default,
//! so every kernel that includes this file and is not specialised has them all and decides at
//! run time. A specialised kernel sets some to false and the driver's compiler removes the code
//! behind them. Every gate stands in front of a run-time test that would fail for the scene
//! anyway, so a specialised kernel computes what the full one does, bit for bit.

// Texture lookups and COLOR_0.
override FEATURE_TEXTURES: bool = true;
// The alpha test inside traversal (MASK and BLEND triangles).
override FEATURE_ALPHA_TEST: bool = true;
// The GGX lobes (metal, dielectric layer); without it every surface is Lambertian.
override FEATURE_GLOSSY: bool = true;
// KHR_materials_transmission and _volume.
override FEATURE_TRANSMISSION: bool = true;
// KHR_materials_clearcoat.
override FEATURE_CLEARCOAT: bool = true;
// KHR_materials_sheen.
override FEATURE_SHEEN: bool = true;
// KHR_materials_anisotropy.
override FEATURE_ANISOTROPY: bool = true;
// KHR_materials_unlit.
override FEATURE_UNLIT: bool = true;
// Emissive triangles as lights.
override FEATURE_AREA_LIGHTS: bool = true;
// KHR_lights_punctual lights.
override FEATURE_PUNCTUAL_LIGHTS: bool = true;
// An environment map.
override FEATURE_ENVIRONMENT_MAP: bool = true;
// First-hit AOVs.
override FEATURE_AOVS: bool = true;
// Adaptive sampling's active mask.
override FEATURE_ADAPTIVE: bool = true;
// The Sobol sampler.
override FEATURE_SOBOL: bool = true;
// The independent PCG sampler.
override FEATURE_INDEPENDENT: bool = true;
// Two-level scenes: instance leaves in traversal, instance transforms in shading.
override FEATURE_INSTANCES: bool = true;
// KHR_materials_diffuse_transmission.
override FEATURE_DIFFUSE_TRANSMISSION: bool = true;
// Smooth thin walls that light passes straight through, shadow rays included.
override FEATURE_PASS_THROUGH: bool = true;
// KHR_materials_iridescence.
override FEATURE_IRIDESCENCE: bool = true;
// KHR_materials_dispersion.
override FEATURE_DISPERSION: bool = true;
