// Placeholder translation unit until the URDF rewriter lands.
namespace safehull {}
