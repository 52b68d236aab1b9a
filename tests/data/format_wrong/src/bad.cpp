// Not formatted: check_format.cmake must refuse it.
int   f( int a ){return a+1;}
