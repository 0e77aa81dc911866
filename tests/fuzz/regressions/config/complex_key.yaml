map:
  projection:
   ? :
  method: gausolver.max_iteranewtoþÿÿön
  ordeéring
