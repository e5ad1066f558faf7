// Placeholder translation unit until the decomposition lands.
namespace safehull {}
