<shape type="rectangle"/>
